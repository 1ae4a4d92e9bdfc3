"""``swingdrive datasheet [CONFIG] [--hysteresis FILE] [--recording FILE] [--spec SPEC.toml] --out FILE.html [--pdf]``.

The drive's figures as a reducer maker's datasheet states them, predicted by the loaded-drive model,
measured from test recordings when given, and judged against a spec (:mod:`swingdrive.rig.datasheet`).
The command only parses, calls and prints.
"""

from __future__ import annotations

from swingdrive.cli.common import add_config_argument, bounded_number, out_path, print_json, print_table
from swingdrive.cli.rig_common import add_read_options, read_options, refuse_overwrite
from swingdrive.exceptions import DataError


def cmd_datasheet(args) -> int:
    """``datasheet``: the datasheet table (predicted, measured, against a spec) as HTML (and PDF), printed or JSON."""
    from swingdrive.cli.common import load_config_warned
    from swingdrive.config.core import read_toml_file
    from swingdrive.rig.datasheet import (
        HEADERS,
        datasheet_table,
        spec_from_document,
        table_rows,
        write_datasheet_html,
        write_datasheet_pdf,
    )
    from swingdrive.rig.hysteresis import parse_thresholds
    from swingdrive.rig.testio import as_test_error

    html_path = out_path(args.out, "--out", (".html", ".htm"))
    pdf_path = out_path(str(html_path.with_suffix(".pdf")), "--pdf") if args.pdf else None
    refuse_overwrite([("--out", html_path), ("--pdf", pdf_path)],
                     [("CONFIG", args.config), ("--hysteresis", args.hysteresis), ("--recording", args.recording), ("--spec", args.spec)])
    spec = spec_from_document(read_toml_file(args.spec, "spec"), str(args.spec)) if args.spec else None
    th = parse_thresholds(args.thresholds)
    cfg = load_config_warned(args.config)
    errors = cfg.error_set()
    opts = read_options(args)
    hyst = bidi = None
    try:
        if args.hysteresis:
            from swingdrive.rig.hysteresis import analyze_hysteresis

            t_r = args.rated_torque
            if t_r is None:
                t_r = cfg.load.rated_torque
            if t_r is None:
                from swingdrive.load import torque_capacity

                t_r = torque_capacity(cfg.design, cfg.load, errors, args.model)
            hyst = analyze_hysteresis(args.hysteresis, t_r, th, opts)
        if args.recording:
            from swingdrive.rig.bidirectional import analyze_bidirectional

            try:
                bidi = analyze_bidirectional(args.recording, cfg.design, opts)
            except DataError as exc:
                if "never reverses" not in str(exc) and "one way only" not in str(exc):
                    raise
                from swingdrive.rig.analysis import analyze_file

                bidi = analyze_file(args.recording, cfg.design, opts)
    except DataError as exc:
        raise as_test_error(exc) from None
    if th and not hyst:
        th_use = th
    else:
        th_use = None
    table = datasheet_table(cfg.design, cfg.load, errors, model=args.model, hysteresis=hyst, bidirectional=bidi, spec=spec,
                            thresholds_Nm=th_use, rated_torque_Nm=hyst.rated_torque_Nm if hyst else args.rated_torque, predict=not args.measured_only, source=str(cfg.path) if cfg.path else "")
    write_datasheet_html(table, html_path)
    pages = write_datasheet_pdf(table, pdf_path) if pdf_path else 0
    if args.json:
        d = table.to_dict()
        d["html"] = str(html_path)
        d["pdf"] = str(pdf_path) if pdf_path else None
        d["pdf_pages"] = pages
        print_json(d)
        return 0
    print(f"datasheet: {table.conditions['config']} ({args.model} model, {table.conditions['contact_law']} contact)")
    print_table([r[:7] for r in table_rows(table)], HEADERS[:7])
    for n in table.notes:
        print(f"  note: {n}")
    if table.passed is not None:
        print(f"  against the spec: {'all figures pass' if table.passed else 'at least one figure FAILS'}")
    print(f"  wrote {html_path}" + (f" and {pdf_path} ({pages} pages)" if pdf_path else ""))
    return 0


def register(subparsers) -> None:
    """Add the ``datasheet`` command."""
    p = subparsers.add_parser("datasheet", help="datasheet figures: predicted, measured, against a spec (HTML, PDF)",
                              description="The drive's datasheet figures (MODEL.md sect. 9): ratio, rated torque, torque "
                                          "capacity, transmission accuracy, lost motion, hysteresis loss, rigidity, K1-K3, backlash.")
    add_config_argument(p)
    p.add_argument("--hysteresis", default=None, metavar="FILE", help="a hysteresis (torque-angle) test recording")
    p.add_argument("--recording", default=None, metavar="FILE", help="a TE test recording (bidirectional, or one way)")
    p.add_argument("--spec", default=None, metavar="SPEC.toml", help="limits per figure, e.g. lost_motion_arcmin = 1.0")
    p.add_argument("--rated-torque", type=bounded_number("--rated-torque", unit="N m", minimum=0, min_inclusive=False), default=None,
                   help="T_R of the hysteresis test [N m] (default [load] rated_torque, else the torque capacity)")
    p.add_argument("--thresholds", default=None, metavar="T1,T2", help="torques [N m] bounding K1, K2, K3")
    p.add_argument("--model", choices=("exact", "linear", "paper"), default="exact", help="TE model of each tooth (exact)")
    p.add_argument("--measured-only", action="store_true", help="no prediction: the measured figures against the spec")
    p.add_argument("--out", required=True, metavar="FILE.html", help="HTML page to write")
    p.add_argument("--pdf", action="store_true", help="also write a PDF next to it (same name, .pdf; ReportLab)")
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    add_read_options(p)
    p.set_defaults(func=cmd_datasheet)
