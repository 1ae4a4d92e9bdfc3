"""``swingdrive rig hysteresis`` and ``swingdrive rig bidirectional``: the datasheet tests.

* ``rig hysteresis FILE --rated-torque T_R [--thresholds T1,T2] [--plot FILE]``: lost motion, hysteresis
  loss, torsional rigidity, K1–K3 from a torque–angle test;
* ``rig bidirectional FILE [--config CONFIG] [--plot FILE]``: transmission accuracy over one output
  revolution, the forward/backward difference and the repeatability across runs.

Registered into the ``rig`` group by :mod:`swingdrive.cli.rig_cmds`. The commands only parse, call
:mod:`swingdrive.rig` and print. A bad recording is one line on stderr and exit code 2.
"""

from __future__ import annotations

from swingdrive.cli.common import plot_and_json, plot_path, print_json, print_table
from swingdrive.cli.rig_common import add_read_options, config_of, read_options, refuse_overwrite
from swingdrive.exceptions import DataError


def _fmt(v, spec=".4g"):
    return "-" if v is None else format(v, spec)


def _tested(analyze):
    """``analyze()``, with a bad recording's :class:`DataError` as the tests' own (``as_test_error``)."""
    from swingdrive.rig.testio import as_test_error

    try:
        return analyze()
    except DataError as exc:
        raise as_test_error(exc) from None


def _print_repairs_notes(r, args) -> None:
    for line in r.repairs:
        print(f"  repaired: {line}")
    for line in r.notes:
        print(f"  note: {line}")
    if args.plot:
        print(f"  plot: {args.plot}")


def cmd_hysteresis(args) -> int:
    """``rig hysteresis``: lost motion [arcmin], hysteresis loss, rigidity [N m/arcmin], K1-K3 of a torque-angle test."""
    from swingdrive.rig.hysteresis import analyze_hysteresis, parse_thresholds

    png = plot_path(args.plot)
    refuse_overwrite([("--plot", png)], [("FILE", args.file)])
    th = parse_thresholds(args.thresholds)
    r = _tested(lambda: analyze_hysteresis(args.file, args.rated_torque, th, read_options(args)))
    if plot_and_json(r, args, png, "swingdrive.rig.plot_tests", "plot_hysteresis"):
        return 0
    print(f"rig hysteresis: {r.source} ({r.rows_used} rows, rated torque {r.rated_torque_Nm:g} N m, "
          f"turning points {r.peak_torque_Nm[0]:.4g} / {r.peak_torque_Nm[1]:.4g} N m)")
    rows = [
        ["lost motion", _fmt(r.lost_motion_arcmin), "arcmin", "mid-points at +-3 % T_R"],
        ["hysteresis loss", _fmt(r.hysteresis_loss_arcmin), "arcmin", "loop width at 0 N m"],
        ["torsional rigidity", _fmt(r.rigidity_Nm_per_arcmin), "N m/arcmin",
         f"mid-line secant {r.rigidity_range_Nm[0]:.4g}..{r.rigidity_range_Nm[1]:.4g} N m "
         f"(+ half {r.rigidity_halves_Nm_per_arcmin[0]:.4g}, - half {r.rigidity_halves_Nm_per_arcmin[1]:.4g})"],
    ]
    if r.k_Nm_per_arcmin:
        t1, t2 = r.thresholds_Nm
        for j, (lo, hi) in enumerate(((0, t1), (t1, t2), (t2, r.rated_torque_Nm))):
            rows.append([f"K{j + 1}", _fmt(r.k_Nm_per_arcmin[j]), "N m/arcmin", f"mid-line secant {lo:g}..{hi:g} N m"])
    rows.append(["repeatability", _fmt(r.repeatability_arcmin), "arcmin", "largest spread of a branch reading over cycles"])
    rows.append(["cycles used", str(r.cycles_used), "", ""])
    print_table(rows, ["figure", "value", "unit", "read as"])
    if r.cycles_used > 1:
        print_table([[str(c["cycle"]), _fmt(c["lost_motion_arcmin"]), _fmt(c["hysteresis_loss_arcmin"]), _fmt(c["rigidity_Nm_per_arcmin"])]
                     for c in r.per_cycle], ["cycle", "lost motion [arcmin]", "hysteresis loss [arcmin]", "rigidity [N m/arcmin]"])
    _print_repairs_notes(r, args)
    return 0


def cmd_bidirectional(args) -> int:
    """``rig bidirectional``: transmission accuracy [arcsec], lost motion in motion, repeatability of a TE test."""
    from swingdrive.rig.bidirectional import analyze_bidirectional

    png = plot_path(args.plot)
    refuse_overwrite([("--plot", png)], [("FILE", args.file), ("--config", args.config)])
    cfg = config_of(args)
    r = _tested(lambda: analyze_bidirectional(args.file, cfg.design, read_options(args), bins_per_rev=args.bins_per_rev))
    if plot_and_json(r, args, png, "swingdrive.rig.plot_tests", "plot_bidirectional"):
        return 0
    print(f"rig bidirectional: {r.source} ({r.rows_used} rows; {r.runs_forward} forward and {r.runs_backward} backward run(s) "
          f"over one output revolution, ratio {r.signed_ratio:g})")
    rows = [
        ["transmission accuracy", _fmt(r.transmission_accuracy_arcsec), "arcsec", "largest + plus largest - deviation over one revolution (worse direction)"],
        ["  forward", _fmt(r.accuracy_forward_arcsec), "arcsec", f"+{r.forward_positive_arcsec:.4g} / -{r.forward_negative_arcsec:.4g}"],
        ["  backward", _fmt(r.accuracy_backward_arcsec), "arcsec", f"+{r.backward_positive_arcsec:.4g} / -{r.backward_negative_arcsec:.4g}"],
        ["lost motion in motion", _fmt(r.lost_motion_in_motion_arcsec), "arcsec",
         f"mean backward - forward (range {r.difference_min_arcsec:.4g} .. {r.difference_max_arcsec:.4g})"],
        ["repeatability", _fmt(r.repeatability_arcsec), "arcsec", "largest spread across runs of one direction"],
    ]
    print_table(rows, ["figure", "value", "unit", "read as"])
    _print_repairs_notes(r, args)
    return 0


def cmd_simulate_test(args) -> int:
    """``rig simulate-test``: write a virtual hysteresis or bidirectional test of the loaded-drive model."""
    from swingdrive.cli.common import load_config_warned, out_path
    from swingdrive.rig.loops import BidirectionalTest, LoopTest
    from swingdrive.rig.synth import write_recording

    path = out_path(args.out, "--out", (".csv", ".csv.gz", ".parquet", ".pq"))
    refuse_overwrite([("--out", path)], [("CONFIG", args.config)])
    cfg = load_config_warned(args.config)
    errors = cfg.error_set()
    if args.test == "hysteresis":
        from swingdrive.rig.loops import write_loop
        from swingdrive.rig.virtual_tests import simulate_hysteresis_model

        t_r = args.rated_torque
        if t_r is None and cfg.load.rated_torque is None:
            from swingdrive.load import torque_capacity

            t_r = torque_capacity(cfg.design, cfg.load, errors, args.model)
        t_r = t_r or cfg.load.rated_torque
        test = LoopTest(peak_torque_Nm=t_r, cycles=args.cycles, friction_Nm=args.friction_nm, torque_noise_Nm=args.torque_noise_nm,
                        angle_noise_arcsec=args.angle_noise_arcsec, counts_per_rev=args.counts_per_rev, seed=args.seed)
        rec, truth = simulate_hysteresis_model(cfg.design, cfg.load, errors, model=args.model, wg_angle_deg=args.wg_angle_deg,
                                               rated_torque_Nm=t_r, test=test, encoder_accuracy_arcsec=args.encoder_accuracy_arcsec)
        write_loop(path, rec)
        rows = len(rec["time_s"])
    else:
        import pyarrow as pa

        from swingdrive.rig.virtual_tests import simulate_bidirectional_model

        test = BidirectionalTest(runs=args.cycles, input_noise_arcsec=args.angle_noise_arcsec / 5.0,
                                 output_noise_arcsec=args.angle_noise_arcsec, output_counts_per_rev=args.counts_per_rev, seed=args.seed)
        rec, truth = simulate_bidirectional_model(cfg.design, cfg.load, errors, model=args.model, test=test,
                                                  output_accuracy_arcsec=args.encoder_accuracy_arcsec,
                                                  input_accuracy_arcsec=args.encoder_accuracy_arcsec / 5.0)
        write_recording(path, [pa.table(rec)])
        rows = len(rec["time_s"])
    if args.json:
        print_json({"out": str(path), "test": args.test, "rows": rows, "seed": args.seed, "model_figures": truth})
        return 0
    print(f"rig simulate-test: wrote {path} ({args.test} test, {rows} rows, seed {args.seed})")
    print_table([[k, _fmt(v) if isinstance(v, float) else str(v)] for k, v in truth.items()], ["model figure", "value"])
    return 0


def register_rig_tests(sub) -> None:
    """Add ``hysteresis`` and ``bidirectional`` to the ``rig`` subcommands."""
    from swingdrive.cli.common import bounded_number

    h = sub.add_parser("hysteresis", help="hysteresis (torque-angle) test: lost motion, hysteresis loss, rigidity, K1-K3",
                       description="Datasheet figures from a torque-angle test (MODEL.md sect. 9, GB/T 40731): one shaft "
                                   "locked, torque ramped through +-T_R; the angle is the output column, the torque torque_Nm.")
    h.add_argument("file", help="recording: CSV, CSV.gz or Parquet with time, angle and torque")
    h.add_argument("--rated-torque", required=True, type=bounded_number("--rated-torque", unit="N m", minimum=0, min_inclusive=False),
                   help="rated torque T_R [N m]")
    h.add_argument("--thresholds", default=None, metavar="T1,T2", help="torques [N m] bounding K1 (0..T1), K2 (T1..T2), K3 (T2..T_R)")
    h.add_argument("--plot", default=None, metavar="FILE", help="figure of the loop with each figure marked (PNG, PDF, SVG)")
    h.add_argument("--json", action="store_true", help="print the result as JSON")
    add_read_options(h)
    h.set_defaults(func=cmd_hysteresis)

    b = sub.add_parser("bidirectional", help="bidirectional TE test: transmission accuracy, lost motion in motion, repeatability",
                       description="A run forward over at least one output revolution and back (repeated for repeatability).")
    b.add_argument("file", help="recording: CSV, CSV.gz or Parquet with time, input and output angles")
    b.add_argument("--config", default=None, help="TOML config of the drive (default: the paper's drive)")
    b.add_argument("--bins-per-rev", type=bounded_number("--bins-per-rev", integer=True, minimum=36, maximum=1 << 16), default=3600,
                   help="points per output revolution (3600: 0.1 deg)")
    b.add_argument("--plot", default=None, metavar="FILE", help="figure of the runs and their difference")
    b.add_argument("--json", action="store_true", help="print the result as JSON")
    add_read_options(b)
    b.set_defaults(func=cmd_bidirectional)

    v = sub.add_parser("simulate-test", help="a virtual hysteresis or bidirectional test of the loaded-drive model",
                       description="Virtual datasheet tests from the loaded-drive model (MODEL.md sect. 9) and the config's errors.")
    v.add_argument("test", choices=("hysteresis", "bidirectional"), help="which test")
    v.add_argument("config", nargs="?", default=None, help="TOML config (default: the paper's drive, no errors)")
    v.add_argument("--out", required=True, metavar="FILE", help="recording to write (.csv, .csv.gz, .parquet)")
    v.add_argument("--model", choices=("exact", "linear", "paper"), default="exact", help="TE model of each tooth (exact)")
    v.add_argument("--rated-torque", type=bounded_number("--rated-torque", unit="N m", minimum=0, min_inclusive=False), default=None,
                   help="hysteresis: T_R [N m] (default [load] rated_torque, else the torque capacity)")
    v.add_argument("--wg-angle-deg", type=bounded_number("--wg-angle-deg", unit="deg", minimum=-1e6, maximum=1e6), default=0.0,
                   help="hysteresis: WG position at which the input is locked [deg] (0)")
    v.add_argument("--cycles", type=bounded_number("--cycles", integer=True, minimum=1, maximum=1000), default=3,
                   help="loops (hysteresis) or forward/backward pairs (bidirectional) (3)")
    v.add_argument("--friction-nm", type=bounded_number("--friction-nm", unit="N m", minimum=0), default=0.0,
                   help="hysteresis: Coulomb friction torque [N m] (0: the model is frictionless)")
    v.add_argument("--torque-noise-nm", type=bounded_number("--torque-noise-nm", unit="N m", minimum=0), default=0.0,
                   help="hysteresis: torque sensor noise RMS [N m] (0)")
    v.add_argument("--angle-noise-arcsec", type=bounded_number("--angle-noise-arcsec", unit="arcsec", minimum=0), default=0.0,
                   help="output angle noise RMS [arcsec] (0; the input gets a fifth of it)")
    v.add_argument("--encoder-accuracy-arcsec", type=bounded_number("--encoder-accuracy-arcsec", unit="arcsec", minimum=0), default=0.0,
                   help="output encoder systematic error [arcsec] (0; the input gets a fifth of it)")
    v.add_argument("--counts-per-rev", type=bounded_number("--counts-per-rev", integer=True, minimum=360), default=None,
                   help="output encoder resolution [counts/rev] (default: not quantised)")
    v.add_argument("--seed", type=bounded_number("--seed", integer=True, minimum=0), default=0, help="seed (0)")
    v.add_argument("--json", action="store_true")
    v.set_defaults(func=cmd_simulate_test)
