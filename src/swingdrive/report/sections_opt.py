"""Report sections built on the analyses: tolerance study, sensitivity, rig, loaded drive.

Each imports its library functions directly: a broken import is a failure, never a missing
section. A section is omitted (with a note) only when the config has nothing for it. A user mistake in the inputs of a present part (a bad
``[tolerances]`` entry, an unreadable recording) is not hidden: its error propagates with its
message. Each section adds its requirements (limit, value, pass / fail) to the results summary.
"""

from __future__ import annotations

from pathlib import Path

from swingdrive.analysis import sensitivity as sens
from swingdrive.analysis import tolerance as tol
from swingdrive.constants import ARCSEC_PER_RAD
from swingdrive.plot import tolerance_plots as tplot
from swingdrive.report import figures as F
from swingdrive.report.blocks import Figure, Para, Requirement, Section, Table, omitted
from swingdrive.report.names import GROUP_NAMES, num
from swingdrive.resolution import index, index_note, te_arcsec, te_note
from swingdrive.rig import analysis as rig
from swingdrive.rig import compare as cmp
from swingdrive.rig import plot as rplot

REPORT_SAMPLES = 20_000  # assemblies in the report's Monte Carlo: the library default (p99 within ~1 %), < 2 s
SOBOL_BASE_SAMPLES = 1024  # Saltelli base sample of the report's Sobol study: indices settle to ~0.02
PAPER_RIG_LIMIT_DEG = 0.02  # Wei 2020 sect. 6: theory and test differ by at most 0.02 deg


def _mc_model(opts):
    return opts.model if opts.model in ("paper", "linear") else "linear"


def _mc_combine(opts):
    return opts.combine if opts.combine in ("loaded", "rigid") else "loaded"


def tolerance_sections(cfg, opts, req, meta) -> list:
    out = []
    design = cfg.design
    spec = cfg.tolerance_spec(design)
    samples = opts.samples or REPORT_SAMPLES
    seed = 0 if opts.seed is None else opts.seed
    model, combine = _mc_model(opts), _mc_combine(opts)
    limit = meta.te_peak_to_peak_limit_arcsec
    if getattr(opts, "study", None) is not None:  # the study already run (the web page's): no rerun
        res = opts.study
        spec, model, combine = res.spec, res.model, res.combine
    else:
        res = tol.monte_carlo(design, spec, samples=samples, seed=seed, model=model, combine=combine,
                              spec_rad=None if limit is None else limit / ARCSEC_PER_RAD)
    out.append(tolerance_section(res, spec, model, combine, req, meta))
    out.append(sensitivity_section(cfg, spec, opts))
    return out


METRIC_NAMES = {"peak_to_peak": "peak-to-peak", "max_abs": "max |TE|", "rms": "RMS", "mean": "mean offset"}


def tolerance_section(res, spec, model, combine, req, meta):
    """The Monte-Carlo section from a :class:`~swingdrive.analysis.tolerance.ToleranceResult`."""
    sec = Section("tolerance", "Tolerance study (Monte Carlo)")
    summ = res.summary()
    rows = []
    for name in ("peak_to_peak", "max_abs", "rms", "mean"):
        s = summ[f"{name}_deg"]
        rows.append([METRIC_NAMES[name]] + [te_arcsec(s[k] * 3600) for k in ("mean", "std", "p50", "p95", "p99")])
    for order, s in summ.get("orders_deg", {}).items():
        rows.append([f"order {order} amplitude"] + [te_arcsec(s[k] * 3600) for k in ("mean", "std", "p50", "p95", "p99")])
    heads = ["TE metric [arcsec]", "mean", "std. dev.", "median", "95th pct.", "99th pct."]
    limit = meta.te_peak_to_peak_limit_arcsec
    # the analysis package's own figure (histogram and CDF)
    fig = F.adopt(tplot.plot_tolerance_distribution(res, None if limit is None else limit / ARCSEC_PER_RAD), 2.9)
    spec_rows = [[GROUP_NAMES.get(name, name.replace("_", " ")), e.get("tolerance_mm"), e.get("distribution"), e.get("count")]
                 for name, e in spec.to_dict().get("entries", {}).items()]
    jam = f" {summ['jam_fraction'] * 100:.3g} % of the assemblies jam somewhere (rigid ring)." if "jam_fraction" in summ else ""
    sec.blocks = [Para(f"{res.samples} assemblies, seed {res.seed}, model {model}, combine {combine}: every part made at "
                         f"random within its tolerance (swingdrive.analysis.tolerance states how a tolerance is read).{jam} "
                         f"{te_note()}")]
    if spec_rows:
        sec.blocks.append(Table("Toleranced features", ["feature", "tolerance [mm]", "distribution", "features drawn"], spec_rows,
                                  widths=[4, 2, 2, 2]))
    sec.blocks += [Table("TE over the simulated drives", heads, rows, widths=[3.4, 1.6, 1.6, 1.6, 1.6, 1.6]),
                   Figure(fig, "Distribution (left) and cumulative share (right) of the peak-to-peak TE over the simulated "
                                 "drives" + ("; the red line is the required limit." if limit is not None else "."))]
    if limit is not None and not res.streamed:  # the yield at the report's limit (a given study may have used another)
        est = res.yield_at(limit / ARCSEC_PER_RAD)
        summ = {**summ, "yield": est["yield"], "yield_ci": est["ci"]}
    if limit is not None and "yield" in summ:
        y, ci = summ["yield"], summ["yield_ci"]
        target = meta.yield_percent
        status = "info" if target is None else ("pass" if ci[0] * 100 >= target else "warn" if y * 100 >= target else "fail")
        req.append(Requirement(f"Share of toleranced drives with TE peak-to-peak ≤ {limit:g} arcsec",
                                 f"≥ {target:g} %" if target is not None else "no target given ([report].yield_percent)",
                                 f"{num(100 * y)} % (95 % interval {num(100 * ci[0])} - {num(100 * ci[1])} %)", status))
    return sec


def sensitivity_section(cfg, spec, opts):
    """Sobol indices of the peak-to-peak TE over the toleranced error groups (:mod:`swingdrive.analysis.sensitivity`)."""
    title = "Sensitivity (Sobol indices)"
    if len(spec.groups) < 2:
        return omitted("sensitivity", title, f"Sobol indices need at least two toleranced error groups; "
                                                f"[tolerances] has {', '.join(spec.groups) or 'none'}: sensitivity omitted.")
    res = sens.sobol_indices(cfg.design, spec, samples=SOBOL_BASE_SAMPLES, seed=opts.seed or 0,
                             model=_mc_model(opts), combine=_mc_combine(opts))
    sec = Section("sensitivity", title)
    fig = F.adopt(tplot.plot_sobol(res), 2.9)
    conf = f"{res.confidence:.0%}"
    rows = [[GROUP_NAMES.get(g, g), f"{num(index(s1), 3)} ± {num(index(c1), 2)}", f"{num(index(st), 3)} ± {num(index(ct), 2)}"]
            for g, s1, c1, st, ct in zip(res.groups, res.S1, res.S1_conf, res.ST, res.ST_conf)]
    sec.blocks = [Para(f"Share of the variance of the {res.metric.replace('_', '-')} TE explained by each error group "
                         f"alone (first order S1) and with its interactions (total order ST); {res.samples} base samples, "
                         f"{res.evaluations} evaluations, model {res.model}, {res.combine}; ± is the {conf} interval. "
                         f"{index_note().capitalize()}"),
                  Table("Sobol indices", ["error group", "first order S1", "total order ST"], rows, widths=[4, 2.5, 2.5])]
    if fig is not None:
        sec.blocks.append(Figure(fig, "Sobol indices per error group with their confidence intervals."))
    return sec


def rig_section(cfg, errors, recording, opts, req):
    """Measured TE (synchronous average of the recording) against the model of the config.

    The analysis (:func:`swingdrive.rig.analysis.analyze_file`), the comparison
    (:func:`swingdrive.rig.compare.compare_with_model`: zero means, phase aligned by
    cross-correlation) and their figures (:mod:`swingdrive.rig.plot`) are the rig package's.
    """
    sec = Section("rig", "Rig comparison")
    an = rig.analyze_file(recording, cfg.design)
    d = an.to_dict()
    names = {"samples": ("samples", ""), "duration_s": ("duration", "s"), "input_speed_rpm": ("input speed", "r/min"),
             "output_speed_rpm": ("output speed", "r/min"), "measured_ratio": ("measured ratio", ""),
             "revolutions": ("output revolutions", ""), "te_peak_to_peak_arcsec": ("TE peak-to-peak (average)", "arcsec"),
             "te_rms_arcsec": ("TE RMS (average)", "arcsec"), "nonsync_rms_deg": ("non-synchronous TE, RMS", "arcsec"),
             "noise_floor_deg": ("noise floor of the order spectrum", "arcsec")}
    to_arcsec = {"nonsync_rms_deg", "noise_floor_deg"}  # TE in one unit throughout: arcsec
    rows = [[n, f"{num(d[k] * 3600.0 if k in to_arcsec and d[k] is not None else d[k])} {u}".strip()]
            for k, (n, u) in names.items() if k in d]
    orders = [[o.get("order"), o.get("label", ""), (o.get("amplitude_deg") or float("nan")) * 3600.0]
              for o in d.get("orders", [])][:12]
    repairs = d.get("data", {}).get("repairs", [])
    sec.blocks = [Para(f"Synchronous average of the measured TE over whole output revolutions (swingdrive.rig.analysis), "
                         f"recording {Path(an.source).name}."),
                  Table("Recording", ["quantity", "value"], rows, widths=[4, 3])]
    if orders:
        sec.blocks.append(Table("Orders of the measured TE", ["order per ring revolution", "label", "amplitude [arcsec]"],
                                  orders, widths=[2, 4, 2]))
    sec.blocks += [Para("data: " + r, "note") for r in repairs]
    sec.blocks.append(Figure(F.adopt(rplot.plot_analysis(an), 6.0), "Measured TE: time trace, synchronous average, order spectrum."))
    model = opts.model
    combine = "loaded" if opts.combine == "single" else opts.combine
    c = cmp.compare_with_model(an, cfg.design, errors, model=model, combine=combine)
    cd = c.to_dict()
    cnames = {"model": ("model", ""), "combine": ("combination of teeth", ""), "shift_deg": ("phase shift applied (ring angle)", "deg"),
              "max_diff_arcsec": ("largest difference", "arcsec"), "rms_diff_arcsec": ("RMS difference", "arcsec"),
              "correlation": ("correlation", ""), "measured_peak_to_peak_deg": ("measured peak-to-peak", "arcsec"),
              "model_peak_to_peak_deg": ("model peak-to-peak", "arcsec")}
    te_deg = {"measured_peak_to_peak_deg", "model_peak_to_peak_deg"}  # TE in arcsec, as everywhere in the report

    def cval(k):
        v = cd[k]
        return v if isinstance(v, str) else num(v * 3600.0 if k in te_deg and v is not None else v)

    crow = [[n, f"{cval(k)} {u}".strip()] for k, (n, u) in cnames.items() if k in cd]
    sec.blocks.append(Table("Measured against the model", ["quantity", "value"], crow, widths=[4, 3]))
    sec.blocks.append(Figure(F.adopt(rplot.plot_comparison(c)),
                               "Measured and model TE (zero mean, model shifted to the best phase), and their difference."))
    if "max_diff_arcsec" in cd:
        diff = cd["max_diff_arcsec"]
        lim = cd.get("paper_max_diff_deg", PAPER_RIG_LIMIT_DEG) * 3600.0
        req.append(Requirement("Rig: largest difference between measured and model TE (Wei 2020 sect. 6 criterion)",
                                 f"≤ {lim:g} arcsec (= {lim / 3600:g}°)", f"{num(diff)} arcsec", "pass" if diff <= lim else "fail"))
    return sec


# --- the loaded drive (swingdrive.load, issue 9) -----------------------------------------------------

def loaded_section(cfg, errors, opts, req):
    """The loaded drive: torque-angle curve, load sharing, contact pressure, datasheet (swingdrive.load);
    the section itself is :func:`swingdrive.report.sections_load.loaded_section`."""
    from swingdrive import load
    from swingdrive.report.sections_load import loaded_section as build

    return build(load, cfg, errors, opts, req)
