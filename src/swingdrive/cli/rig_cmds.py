"""``swingdrive rig ...``: test-rig recordings (Wei 2020, sect. 6).

* ``rig simulate [CONFIG] --out FILE``: a virtual rig recording of the config's drive and errors;
* ``rig analyze FILE``: measured TE, synchronous average, order spectrum;
* ``rig compare FILE --config CONFIG``: measured against the model, phase-aligned;
* ``rig identify FILE --config CONFIG``: component errors estimated from the measured TE.

The commands only parse, call :mod:`swingdrive.rig` and print.
"""

from __future__ import annotations

import math

from swingdrive.cli.common import bounded_number, out_path, plot_and_json, plot_path, print_json, print_table
from swingdrive.cli.rig_common import add_read_options, config_of, read_options
from swingdrive.constants import ARCSEC_PER_DEG, DRIVE_COMBINES, FIRST_ORDER_MODELS, LINEAR_COMBINES, MODELS
from swingdrive.exceptions import ConfigError


def _analyze(args, design):
    from swingdrive.rig.analysis import analyze_file

    return analyze_file(
        args.file,
        design,
        read_options(args),
        drift=args.drift,
        bins_per_rev=args.bins_per_rev,
        top=args.top,
        progress=not args.quiet,
    )


def _fmt(v, digits=5):
    return f"{v:.{digits}g}"


def _print_analysis(r):
    print(f"rig analyze: {r.source} ({r.format}, {r.samples} rows, {r.duration_s:.4g} s at {r.sample_rate_hz:.6g} Hz, "
          f"input {r.speed_rpm:.5g} r/min, output {r.output_speed_rpm:.5g} r/min)")
    what = "output revolutions" if r.period_revs == 1 else f"output revolutions ({r.period_revs} per hunting period)"
    drift = f", drift {r.drift_deg_per_rev:.4g} deg/rev removed" if r.drift_deg_per_rev is not None else ""
    print(f"  {r.revolutions} whole {what} averaged, {r.bins_per_rev} points per revolution; "
          f"offset {r.offset_deg:.6g} deg removed{drift}")
    print(f"  TE of the synchronous average: peak-to-peak {r.te_peak_to_peak_deg:.5f} deg "
          f"({r.te_peak_to_peak_deg * ARCSEC_PER_DEG:.1f}\"), RMS {r.te_rms_deg:.5f} deg ({r.te_rms_deg * ARCSEC_PER_DEG:.1f}\")")
    print(f"  raw TE: peak-to-peak {r.raw_peak_to_peak_deg:.5f} deg, RMS {r.raw_rms_deg:.5f} deg; "
          f"non-synchronous RMS {r.nonsync_rms_deg * ARCSEC_PER_DEG:.3g}\"; amplitude 1-sigma {r.amplitude_sigma_deg * ARCSEC_PER_DEG:.2g}\"")
    if r.torque:
        t = r.torque
        print(f"  torque: mean {t['mean']:.4g} N m (std {t['std']:.3g}, {t['min']:.4g} .. {t['max']:.4g})")
    rows = [[f"{o.order:g}", f"{o.amplitude_deg:.6f}", f"{o.amplitude_deg * ARCSEC_PER_DEG:.2f}", f"{o.phase_deg:.1f}", o.label]
            for o in r.orders]
    print_table(rows, ["order", "amplitude [deg]", "[arcsec]", "phase [deg]", "expected from"])
    for line in r.report.lines():
        print(f"  repaired: {line}")
    for line in r.notes:
        print(f"  note: {line}")


def cmd_analyze(args) -> int:
    """``rig analyze``: measured TE, synchronous average and order spectrum, printed (or JSON), plotted, as CSV."""
    cfg = config_of(args)
    png = plot_path(args.plot)
    csv_path = out_path(args.csv, "--csv") if args.csv else None
    r = _analyze(args, cfg.design)
    if png:
        from swingdrive.rig.plot import plot_analysis

        plot_analysis(r, png)
    if csv_path:
        _write_sync_csv(csv_path, r)
    if args.json:
        print_json(r.to_dict())
    else:
        _print_analysis(r)
        if args.plot:
            print(f"  plot: {args.plot}")
    return 0


def _write_sync_csv(path, r):
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("ring_angle_deg,te_deg,te_arcsec,revolutions\n")
        for a, v, n in zip(r.angle_deg, r.sync_te_deg, r.sync_count):
            fh.write(f"{a:.6f},{v:.9g},{v * ARCSEC_PER_DEG:.6g},{int(n)}\n")


def _parse_orders(text):
    """``"order:amplitude_arcsec:phase_deg,..."`` -> list of (order, amplitude [deg], phase [deg])."""
    out = []
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        parts = item.split(":")
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            vals = None
        if vals is None or len(vals) not in (2, 3) or not all(math.isfinite(v) for v in vals) or vals[0] <= 0:
            raise ConfigError(f"--orders={text!r}: each item must be ORDER:AMPLITUDE_ARCSEC[:PHASE_DEG] with ORDER > 0, e.g. 12:40:30")
        out.append((vals[0], vals[1] / ARCSEC_PER_DEG, vals[2] if len(vals) == 3 else 0.0))
    if not out:
        raise ConfigError(f"--orders={text!r}: give at least one ORDER:AMPLITUDE_ARCSEC[:PHASE_DEG]")
    return out


def _add_sim_options(p):
    g = p.add_argument_group("virtual rig (defaults: Wei 2020, sect. 6; a [rig] table of the config sets them too)")
    g.add_argument("--speed-rpm", type=float, default=None, help="input speed [r/min] (1600)")
    g.add_argument("--duration-s", type=float, default=None, help="recording length [s] (2)")
    g.add_argument("--sample-rate-hz", type=float, default=None, help="sample rate [Hz] (20000)")
    g.add_argument("--ripple", dest="ripple_fraction", type=float, default=None, help="speed ripple, fraction of the speed (0.002)")
    g.add_argument("--ripple-hz", type=float, default=None, help="speed ripple frequency [Hz] (once per input revolution)")
    g.add_argument("--input-accuracy-arcsec", type=float, default=None, help="input encoder accuracy [arcsec] (2)")
    g.add_argument("--output-accuracy-arcsec", type=float, default=None, help="output encoder accuracy [arcsec] (10)")
    g.add_argument("--input-noise-arcsec", type=float, default=None, help="input reading noise RMS [arcsec] (0.1)")
    g.add_argument("--output-noise-arcsec", type=float, default=None, help="output reading noise RMS [arcsec] (0.5)")
    g.add_argument("--input-lines", type=int, default=None, help="input encoder lines per revolution (18000)")
    g.add_argument("--output-lines", type=int, default=None, help="output encoder lines per revolution (18000)")
    g.add_argument("--counts-per-line", type=int, default=None, help="counts per line (100: 0.72\" per count)")
    g.add_argument("--angles", choices=("wrapped", "cumulative", "counts"), default=None, help="what the angle columns hold (wrapped)")
    g.add_argument("--counter-bits", type=int, default=None, help="with --angles counts: counter width [bit] (64)")
    g.add_argument("--torque-nm", dest="torque_Nm", type=float, default=None, help="load torque [N m] (20)")
    g.add_argument("--input-start-deg", type=float, default=None, help="WG angle at t = 0 [deg] (0)")
    g.add_argument("--input-zero-deg", type=float, default=None, help="WG angle at which the input encoder reads 0 [deg] (0)")
    g.add_argument("--output-zero-deg", type=float, default=None, help="ring angle at which the output encoder reads 0 [deg] (0)")
    g.add_argument("--seed", type=int, default=None, help="seed of all random draws (0)")


def cmd_simulate(args) -> int:
    """``rig simulate``: write a virtual rig recording of the config's drive and errors (or of given orders)."""
    from swingdrive.config import rig_from_options
    from swingdrive.rig.synth import order_te, simulate, write_recording

    cfg = config_of(args)
    design = cfg.design
    rig = rig_from_options(cfg.rig, vars(args))
    out_path(args.out, "--out")
    if args.orders:
        te = order_te(_parse_orders(args.orders), design.signed_ratio)
        source = f"orders {args.orders}"
        curve = None
    else:
        from swingdrive.rig.virtual import model_te_function

        te, curve = model_te_function(design, cfg.error_set(), model=args.model, combine=args.combine)
        source = f"{args.model} model, {args.combine} teeth, errors of {cfg.path or 'no config (zero errors)'}"
    path = write_recording(args.out, simulate(te, design.signed_ratio, rig), args.out_format)
    if args.json:
        d = {"out": str(path), "rows": rig.rows, "duration_s": rig.duration_s, "sample_rate_hz": rig.sample_rate_hz,
             "speed_rpm": rig.speed_rpm, "angles": rig.angles, "seed": rig.seed, "te_source": source}
        if curve is not None:
            d["model_te_peak_to_peak_deg"] = curve["peak_to_peak_deg"]
        print_json(d)
    else:
        print(f"rig simulate: wrote {path} ({rig.rows} rows, {rig.duration_s:g} s at {rig.sample_rate_hz:g} Hz, "
              f"input {rig.speed_rpm:g} r/min, angles {rig.angles}, seed {rig.seed})")
        print(f"  TE from {source}")
        if curve is not None:
            print(f"  model TE peak-to-peak {curve['peak_to_peak_deg']:.5f} deg ({curve['peak_to_peak_deg'] * ARCSEC_PER_DEG:.1f}\")")
        print(f"  encoders: input +-{rig.input_encoder.accuracy_arcsec:g}\", output +-{rig.output_encoder.accuracy_arcsec:g}\", "
              f"{rig.input_encoder.counts_per_rev} / {rig.output_encoder.counts_per_rev} counts per revolution")
    return 0


def cmd_compare(args) -> int:
    """``rig compare``: the measured TE against the config's model, phase-aligned, printed (or JSON) and plotted."""
    from swingdrive.rig.compare import compare_with_model

    cfg = config_of(args)
    png = plot_path(args.plot)
    r = _analyze(args, cfg.design)
    c = compare_with_model(r, cfg.design, cfg.error_set(), model=args.model, combine=args.combine,
                           align=not args.no_align,
                           max_shift_deg=args.max_shift_deg)
    if png:
        from swingdrive.rig.plot import plot_comparison

        plot_comparison(c, png, output_accuracy_arcsec=args.output_accuracy_arcsec)
    if args.json:
        print_json(c.to_dict())
    else:
        print(f"rig compare: {r.source} against the {c.model} model ({c.combine}) of {cfg.path}")
        print(f"  measured TE p-p {c.measured_peak_to_peak_deg:.5f} deg, model p-p {c.model_peak_to_peak_deg:.5f} deg")
        print(f"  phase alignment: model shifted by {c.shift_deg:+.4g} deg of ring angle" + ("" if c.aligned else " (not aligned)"))
        print(f"  difference: max {c.max_diff_deg:.5f} deg ({c.max_diff_deg * ARCSEC_PER_DEG:.1f}\"), RMS {c.rms_diff_deg:.5f} deg "
              f"({c.rms_diff_deg * ARCSEC_PER_DEG:.1f}\"), correlation {c.correlation:.4f}")
        print(f"  Wei 2020, sect. 6 criterion (max difference {c.paper_max_diff_deg:g} deg): "
              f"{'met' if c.max_diff_deg <= c.paper_max_diff_deg else 'NOT met'}")
        for line in r.report.lines():
            print(f"  repaired: {line}")
        if args.plot:
            print(f"  plot: {args.plot}")
    return 0


def cmd_identify(args) -> int:
    """``rig identify``: component errors estimated from the measured TE, printed (or JSON) and plotted."""
    from swingdrive.rig.identify import identify_errors

    cfg = config_of(args)
    png = plot_path(args.plot)
    groups = None if args.groups is None else [g.strip() for g in args.groups.split(",") if g.strip()]
    if groups == []:
        raise ConfigError(f"--groups={args.groups!r}: give at least one error group, comma-separated (default: all)")
    r = _analyze(args, cfg.design)
    ident = identify_errors(r, cfg.design, groups=groups, prior_mm=args.prior_mm, regularization=args.regularization,
                            model=args.model, combine=args.combine, input_accuracy_arcsec=args.input_accuracy_arcsec,
                            output_accuracy_arcsec=args.output_accuracy_arcsec)
    if plot_and_json(ident, args, png, "swingdrive.rig.plot", "plot_identification"):
        return 0
    print(f"rig identify: {r.source}: {ident.n_points} TE points, orders up to {ident.n_orders}, {len(ident.names)} parameters "
          f"({ident.model} model, {ident.combine} teeth), prior {ident.prior_mm:g} mm")
    print(f"  fit: residual RMS {ident.residual_rms_deg * ARCSEC_PER_DEG:.2f}\" of {ident.data_rms_deg * ARCSEC_PER_DEG:.2f}\" "
          f"(including the encoders' own errors); white residual {ident.noise_scale:.3g} x the measurement noise")
    rows = []
    for e, res in zip(ident.summary(), ident.resolution):
        rows.append([e["name"], e["value"], e["sigma"], e["unit"], f"{res:.2f}", "" if e["identifiable"] else "not separable"])
    print_table(rows, ["parameter", "estimate", "1-sigma", "unit", "resolution", ""])
    if ident.no_influence:
        print(f"  no first-order influence on the TE ({ident.combine} teeth), not estimable: {', '.join(ident.no_influence)}")
    if ident.unidentifiable:
        print("  directions the data cannot separate (singular value of the prior-scaled problem: < 1 not separable, < 10 weakly):")
        for u in ident.unidentifiable:
            if u["kind"] == "more":
                print(f"    {u['description']}")
            else:
                print(f"    {u['kind']} (singular value {u['singular_value']:.3g}): {u['description']}")
    for line in ident.notes:
        print(f"  note: {line}")
    for line in r.report.lines():
        print(f"  repaired: {line}")
    if args.plot:
        print(f"  plot: {args.plot}")
    return 0


def register(subparsers) -> None:
    """Add ``rig`` and its commands (``analyze``, ``simulate``, ``compare``, ``identify``, the datasheet tests)."""
    p = subparsers.add_parser("rig", help="test-rig recordings: simulate, analyze, compare with the model, identify errors",
                              description="Test-rig recordings of the TE (Wei 2020, sect. 6).")
    sub = p.add_subparsers(dest="rig_command", metavar="RIG_COMMAND")
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])

    a = sub.add_parser("analyze", help="measured TE: synchronous average, RMS, order spectrum")
    a.add_argument("file", help="recording: CSV, CSV.gz or Parquet")
    a.add_argument("--config", default=None, help="TOML config of the drive (default: the paper's drive)")
    a.add_argument("--json", action="store_true", help="print the result as JSON")
    a.add_argument("--plot", default=None, metavar="FILE", help="write a figure (PNG, PDF, SVG)")
    a.add_argument("--csv", default=None, metavar="FILE", help="write the synchronous average as CSV")
    _add_analysis_options(a)
    add_read_options(a)
    a.set_defaults(func=cmd_analyze)

    s = sub.add_parser("simulate", help="a virtual rig recording of a config's drive and errors")
    s.add_argument("config", nargs="?", default=None, help="TOML config (default: the paper's drive, no errors)")
    s.add_argument("--out", required=True, metavar="FILE", help="recording to write (.csv, .csv.gz, .parquet)")
    s.add_argument("--format", dest="out_format", choices=("auto", "csv", "parquet"), default="auto")
    s.add_argument("--orders", default=None, help="instead of the model: a TE of known orders, ORDER:AMP_ARCSEC[:PHASE_DEG],...")
    s.add_argument("--model", choices=MODELS, default="exact", help="TE model (exact)")
    s.add_argument("--combine", choices=DRIVE_COMBINES, default="loaded", help="how the teeth share the load (loaded)")
    s.add_argument("--json", action="store_true")
    _add_sim_options(s)
    s.set_defaults(func=cmd_simulate)

    c = sub.add_parser("compare", help="measured TE against the model of a config")
    c.add_argument("file")
    c.add_argument("--config", required=True, help="TOML config with the drive's [errors]")
    c.add_argument("--model", choices=MODELS, default="exact")
    c.add_argument("--combine", choices=DRIVE_COMBINES, default="loaded")
    c.add_argument("--no-align", action="store_true", help="do not shift the model to the best cross-correlation")
    c.add_argument("--max-shift-deg", type=float, default=None, help="largest alignment shift searched [deg of ring angle] (whole period)")
    c.add_argument("--output-accuracy-arcsec", type=bounded_number("--output-accuracy-arcsec", unit="arcsec", minimum=0), default=10.0, help="output encoder accuracy shaded in the plot [arcsec] (10)")
    c.add_argument("--json", action="store_true")
    c.add_argument("--plot", default=None, metavar="FILE", help="overlay figure")
    _add_analysis_options(c)
    add_read_options(c)
    c.set_defaults(func=cmd_compare)

    i = sub.add_parser("identify", help="estimate component errors from the measured TE")
    i.add_argument("file")
    i.add_argument("--config", required=True, help="TOML config of the drive")
    i.add_argument("--groups", default=None, help="error groups to estimate, comma-separated (default: all)")
    i.add_argument("--prior-mm", type=float, default=0.01, help="prior scale of every error [mm]: lambda = 1/prior^2 (0.01)")
    i.add_argument("--regularization", type=float, default=None, help="instead: Tikhonov lambda relative to the largest eigenvalue of J^T W J")
    i.add_argument("--input-accuracy-arcsec", type=bounded_number("--input-accuracy-arcsec", unit="arcsec", minimum=0), default=2.0, help="input encoder accuracy [arcsec] (2, Wei 2020)")
    i.add_argument("--output-accuracy-arcsec", type=bounded_number("--output-accuracy-arcsec", unit="arcsec", minimum=0), default=10.0, help="output encoder accuracy [arcsec] (10, Wei 2020)")
    i.add_argument("--model", choices=FIRST_ORDER_MODELS, default="linear", help="influence coefficients from this model (linear)")
    i.add_argument("--combine", choices=LINEAR_COMBINES, default="loaded", help="teeth combination of the influence (loaded)")
    i.add_argument("--json", action="store_true")
    i.add_argument("--plot", default=None, metavar="FILE", help="figure of the estimates")
    _add_analysis_options(i)
    add_read_options(i)
    i.set_defaults(func=cmd_identify)

    from swingdrive.cli.rigtest_cmds import register_rig_tests  # hysteresis, bidirectional (issue 10)

    register_rig_tests(sub)


def _add_analysis_options(p):
    g = p.add_argument_group("analysis")
    g.add_argument("--drift", action="store_true", help="also remove a linear drift")
    g.add_argument("--bins-per-rev", type=int, default=None, help="resampling points per output revolution (default: from the sample density)")
    g.add_argument("--top", type=bounded_number("--top", integer=True, minimum=0, maximum=1000), default=8, help="strongest unexpected orders to list (8)")
