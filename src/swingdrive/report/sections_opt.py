"""Report sections that rest on optional parts of the library: tolerance study, sensitivity, rig.

Each looks its library functions up when it runs (:func:`swingdrive.report.data.optional`); if a
part is missing the section is replaced by a note, so that a report of a design never fails
because an analysis package is absent. A user mistake in the inputs of a present part (a bad
``[tolerances]`` entry, an unreadable recording) is not hidden: its error propagates with its
message.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from swingdrive.report import data as D
from swingdrive.report import figures as F

REPORT_SAMPLES = 20_000  # assemblies in the report's Monte Carlo: the library default (p99 within ~1 %), < 2 s
SOBOL_BASE_SAMPLES = 1024  # Saltelli base sample of the report's Sobol study: indices settle to ~0.02
ARCSEC_PER_RAD = 180.0 / math.pi * 3600.0


def _b():  # late import: build imports this module
    from swingdrive.report import build

    return build


def _mc_model(opts):
    return opts.model if opts.model in ("paper", "linear") else "linear"


def _mc_combine(opts):
    return opts.combine if opts.combine in ("loaded", "rigid") else "loaded"


def tolerance_sections(cfg, opts) -> list:
    b = _b()
    out = []
    tol, missing = D.optional("swingdrive.analysis.tolerance", "monte_carlo", "tolerances_from_table")
    if missing:
        out.append(b._omitted("tolerance", "Tolerance study", missing.note()))
        return out
    design = cfg.design
    spec = tol.tolerances_from_table(cfg.tolerances, design)
    samples = opts.samples or REPORT_SAMPLES
    seed = 0 if opts.seed is None else opts.seed
    model, combine = _mc_model(opts), _mc_combine(opts)
    if getattr(opts, "study", None) is not None:  # the study already run (the web page's): no rerun
        res = opts.study
        spec, model, combine = res.spec, res.model, res.combine
    else:
        res = tol.monte_carlo(design, spec, samples=samples, seed=seed, model=model, combine=combine)
    out.append(tolerance_section(res, spec, model, combine))
    out.append(sensitivity_section(cfg, spec, opts))
    return out


def tolerance_section(res, spec, model, combine):
    """The Monte-Carlo section from a :class:`~swingdrive.analysis.tolerance.ToleranceResult`."""
    b = _b()
    sec = b.Section("tolerance", "Tolerance study (Monte Carlo)")
    summ = res.summary()
    rows = []
    for name in ("peak_to_peak", "max_abs", "rms", "mean"):
        s = summ[f"{name}_deg"]
        rows.append([name.replace("_", " "), s["mean"] * 3600, s["std"] * 3600, s["p50"] * 3600, s["p95"] * 3600, s["p99"] * 3600])
    for order, s in summ.get("orders_deg", {}).items():
        rows.append([f"order {order} amplitude", s["mean"] * 3600, s["std"] * 3600, s["p50"] * 3600, s["p95"] * 3600, s["p99"] * 3600])
    heads = ["metric [arcsec]", "mean", "std", "p50", "p95", "p99"]
    p2p = np.asarray(res.peak_to_peak) * ARCSEC_PER_RAD
    pp = summ["peak_to_peak_deg"]
    tplot, _ = D.optional("swingdrive.plot.tolerance_plots", "plot_tolerance_distribution")
    if tplot is not None:  # the analysis package's own figure (histogram and CDF)
        fig = tplot.plot_tolerance_distribution(res)
    else:
        fig = F.histogram_figure(p2p, f"Peak-to-peak TE of {res.samples} simulated drives ({model}, {combine})",
                                 "peak-to-peak TE [arcsec]", {"p95": pp["p95"] * 3600, "p99": pp["p99"] * 3600})
    spec_rows = [[name, e.get("tolerance_mm"), e.get("distribution"), e.get("count")]
                 for name, e in spec.to_dict().get("entries", {}).items()]
    jam = f" {summ['jam_fraction'] * 100:.3g} % of the assemblies jam." if "jam_fraction" in summ else ""
    sec.body = (
        f"<p>{res.samples} assemblies, seed {res.seed}, model {b.esc(model)}, combine {b.esc(combine)}: every part made "
        f"at random within its tolerance (see <code>swingdrive.analysis.tolerance</code> for the reading of a tolerance).{jam}</p>"
        + (b.table(spec_rows, ["toleranced feature", "tolerance [mm]", "law", "features drawn"]) if spec_rows else "")
        + b.table(rows, heads) + b.figure_html(fig, "Distribution of the peak-to-peak TE over the simulated drives.")
    )
    sec.figures.append(("peak-to-peak TE distribution", fig))
    sec.lines = [f"{res.samples} assemblies, seed {res.seed}, {model}, {combine}"] + b._lines_of(rows, heads)
    return sec


def sensitivity_section(cfg, spec, opts):
    """Sobol indices of the peak-to-peak TE over the toleranced error groups (:mod:`swingdrive.analysis.sensitivity`)."""
    b = _b()
    title = "Sensitivity (Sobol indices)"
    sens, missing = D.optional("swingdrive.analysis.sensitivity", "sobol_indices")
    if missing:
        return b._omitted("sensitivity", title, missing.note())
    if len(spec.groups) < 2:
        return b._omitted("sensitivity", title, f"Sobol indices need at least two toleranced error groups; "
                                                f"[tolerances] has {', '.join(spec.groups) or 'none'}: sensitivity omitted.")
    res = sens.sobol_indices(cfg.design, spec, samples=SOBOL_BASE_SAMPLES, seed=opts.seed or 0,
                             model=_mc_model(opts), combine=_mc_combine(opts))
    sec = b.Section("sensitivity", title)
    splot, _ = D.optional("swingdrive.plot.tolerance_plots", "plot_sobol")
    if splot is not None:
        fig = splot.plot_sobol(res)
    else:
        fig = F.bar_figure(res.groups, res.S1, res.ST, f"Sobol indices of the {res.metric.replace('_', '-')} TE over the error groups")
    rows = [[g, s1, c1, st, ct] for g, s1, c1, st, ct in zip(res.groups, res.S1, res.S1_conf, res.ST, res.ST_conf)]
    heads = ["error group", "S1", f"S1 +- ({res.confidence:.0%})", "ST", f"ST +- ({res.confidence:.0%})"]
    sec.body = (f"<p>Share of the variance of the {b.esc(res.metric.replace('_', '-'))} TE explained by each error group "
                f"alone (S1) and with its interactions (ST); {res.samples} base samples, {res.evaluations} evaluations, "
                f"model {b.esc(res.model)}, {b.esc(res.combine)}.</p>"
                + b.table(rows, heads) + b.figure_html(fig, "Sobol indices per error group."))
    sec.figures.append(("Sobol indices", fig))
    sec.lines = b._lines_of(rows, heads)
    return sec


def rig_section(cfg, errors, recording, opts):
    """Measured TE (synchronous average of the recording) against the model of the config.

    The analysis (:func:`swingdrive.rig.analysis.analyze_file`), the comparison
    (:func:`swingdrive.rig.compare.compare_with_model`: zero means, phase aligned by
    cross-correlation) and their figures (:mod:`swingdrive.rig.plot`) are the rig package's.
    """
    b = _b()
    rig, missing = D.optional("swingdrive.rig.analysis", "analyze_file")
    if missing:
        return b._omitted("rig", "Rig comparison", missing.note())
    sec = b.Section("rig", "Rig comparison")
    an = rig.analyze_file(recording, cfg.design)
    d = an.to_dict()
    keys = ("samples", "duration_s", "input_speed_rpm", "output_speed_rpm", "measured_ratio", "revolutions",
            "te_peak_to_peak_arcsec", "te_rms_arcsec", "nonsync_rms_deg", "noise_floor_deg")
    rows = [[k, d[k]] for k in keys if k in d]
    orders = [[o.get("order"), o.get("label", ""), (o.get("amplitude_deg") or float("nan")) * 3600.0]
              for o in d.get("orders", [])][:12]
    repairs = d.get("data", {}).get("repairs", [])
    parts = ["<p>Synchronous average of the measured TE over whole output revolutions "
             f"(<code>swingdrive.rig.analysis</code>), recording <code>{b.esc(Path(an.source).name)}</code>.</p>",
             b.table(rows, ["quantity", "value"])]
    if orders:
        parts.append(b.table(orders, ["order / ring rev", "label", "amplitude [arcsec]"]))
    parts += [b.note_html("data: " + r) for r in repairs]
    rplot, _ = D.optional("swingdrive.rig.plot", "plot_analysis", "plot_comparison")
    if rplot is not None:
        fig = rplot.plot_analysis(an)
        parts.append(b.figure_html(fig, "Measured TE: time trace, synchronous average, order spectrum."))
        sec.figures.append(("rig analysis", fig))
    cmp, cmp_missing = D.optional("swingdrive.rig.compare", "compare_with_model")
    lines = b._lines_of(rows, ["quantity", "value"]) + [f"data: {r}" for r in repairs]
    if cmp is None:
        parts.append(b.note_html(cmp_missing.note()))
    else:
        model = opts.model
        combine = "loaded" if opts.combine == "single" else opts.combine
        c = cmp.compare_with_model(an, cfg.design, errors, model=model, combine=combine)
        cd = c.to_dict()
        crow = [[k, cd[k]] for k in ("model", "combine", "shift_deg", "max_diff_arcsec", "rms_diff_arcsec", "correlation",
                                      "measured_peak_to_peak_deg", "model_peak_to_peak_deg", "paper_max_diff_deg",
                                      "paper_criterion_met") if k in cd]
        parts += ["<h3>Measured against the model</h3>", b.table(crow, ["quantity", "value"])]
        if rplot is not None:
            fig = rplot.plot_comparison(c)
            parts.append(b.figure_html(fig, "Measured and model TE (zero mean, model shifted to the best phase), and their difference."))
            sec.figures.append(("rig vs model", fig))
        lines += [""] + b._lines_of(crow, ["quantity", "value"])
    sec.body = "".join(parts)
    sec.lines = lines
    return sec
