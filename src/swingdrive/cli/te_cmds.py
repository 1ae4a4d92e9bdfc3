"""CLI: ``te`` (transmission error of a config), ``paper`` (the paper's study), ``verify`` (model check)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from swingdrive.cli.common import (
    add_config_argument,
    load_config_warned,
    out_path,
    parse_angle_list,
    plot_path,
    print_json,
    print_table,
    to_jsonable,
)
from swingdrive.constants import COMBINES, LINEAR_COMBINES, MC_STEP_DEG, MODELS, PAPER_STUDY_STEP_DEG, TE_STEP_DEG
from swingdrive.exceptions import ConfigError
from swingdrive.resolution import te_arcsec, te_note


def cmd_te(args) -> int:
    """``swingdrive te``: TE of a config over WG angles (peak-to-peak, max, RMS [arcsec]; CSV and plot).

    Exit 0; 2 on bad input.
    """
    from swingdrive.te import transmission_error

    cfg = load_config_warned(args.config)
    errors = cfg.error_set()
    phi = np.radians(parse_angle_list(args.wg_angle)) if args.wg_angle else None
    csv_path = out_path(args.csv, "--csv") if args.csv else None
    png_path = plot_path(args.plot)
    res = transmission_error(cfg.design, errors, phi, model=args.model, combine=args.combine, tooth=args.tooth,
                             step_deg=args.step_deg, load=cfg.load)
    if csv_path:
        from swingdrive.io.tables import write_te_csv

        write_te_csv(csv_path, res, jam=args.combine == "rigid")
    if png_path:
        import matplotlib.pyplot as plt

        from swingdrive.plot import save_figure
        from swingdrive.plot.te_plots import plot_te

        fig, ax = plt.subplots(figsize=(9, 3.8))
        plot_te(res, ax, unit="arcsec")
        ax.set_title(f"TE, model {res.model}, combine {res.combine}" + (f", tooth {args.tooth}" if args.combine == "single" else ""))
        fig.tight_layout()
        save_figure(fig, png_path, dpi=120, where="--plot", tight=False, close=True, formats=None)
    if args.json:
        print_json(res.to_dict())
        return 0
    v = res.te[res.valid]

    def arcsec(rad):  # no valid point: "-", never "nan"; round-off below the resolution: 0
        return f"{te_arcsec(math.degrees(rad) * 3600):.3f}" if v.size else "-"

    none = "" if v.size else " (no valid point)"
    rows = [
        ["points", f"{res.te.size}", ""],
        ["valid points", f"{int(res.valid.sum())}", "outside dwell masks, converged"],
        ["peak-to-peak", arcsec(res.peak_to_peak()), "arcsec" + none],
        ["max |TE|", arcsec(res.max_abs()), "arcsec" + none],
        ["RMS", arcsec(float(np.sqrt(np.mean(v**2))) if v.size else 0.0), "arcsec" + none],
    ]
    if args.combine == "rigid":
        rows.append(["jammed points", f"{int(res.jam.sum())}", "no ring position satisfies every tooth"])
    if args.combine == "loaded":
        rows.append(["load torque", f"{res.info['load_torque_Nm']:g}",
                     f"N·m ([load] torque; {res.info['contact_law']} contacts, wind-up included)"])
        rows.append(["mean TE", arcsec(float(v.mean()) if v.size else 0.0), "arcsec (the elastic wind-up)"])
        rows.append(["teeth carrying, min / max", f"{res.info['teeth_loaded_min']} / {res.info['teeth_loaded_max']}", ""])
    if "unsolved_tooth_points" in res.info:
        rows.append(["unsolved tooth-points", f"{res.info['unsolved_tooth_points']}",
                     "no contact exists (roller wedged near a dwell); left out"])
    print(f"transmission error: model {res.model}, combine {res.combine}")
    print_table(rows, ["quantity", "value", "unit / note"])
    print(te_note())
    for f, what in ((csv_path, "curve"), (png_path, "plot")):
        if f:
            print(f"{what} written to {f}")
    return 0


def cmd_paper(args) -> int:
    """``swingdrive paper``: the paper's study (Wei 2020, sect. 5) as figures, curves and summary.json (TE [deg]).

    Exit 0; 2 on bad input.
    """
    from swingdrive.design import PAPER_DESIGN
    from swingdrive.plot.te_plots import plot_paper_study
    from swingdrive.te.api import ring_revolution
    from swingdrive.te.study import PAPER_CLAIMS, paper_study

    models = tuple(args.models.split(","))
    for m in models:
        if m not in MODELS:
            raise ConfigError(f"--models={args.models!r}: {m!r} is not one of {', '.join(MODELS)}")
    ring_revolution(PAPER_DESIGN, args.step_deg)  # a bad --step-deg is an error before any work starts
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out={args.out!r}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out={args.out!r}: cannot create the folder ({exc.strerror or exc})") from None
    print("computing the paper's study (Wei 2020, sect. 5) ...", file=sys.stderr)
    study = paper_study(models=models, combine=args.combine, step_deg=args.step_deg)
    files = plot_paper_study(study, str(out) + "/")
    from swingdrive.io.tables import write_curve_csv

    for (g, m), res in study.curves.items():
        write_curve_csv(out / f"curve_{g}_{m}.csv", res.ring_angle, res.te_deg, res.valid)
    summary = study.to_dict()
    import json

    (out / "summary.json").write_text(json.dumps(to_jsonable(summary), indent=1))
    if args.json:
        print_json(summary)
        return 0
    print(f"Wei 2020 sect. 5 recomputed (errors 0.006 mm, phases 60 deg, one tooth, combine {args.combine}); TE [deg]:")
    def cell(v):
        return "-" if v is None else f"{v:.4f}"

    rows = [[r["error"]] + [cell(r[f"{m}_max_abs_deg"]) for m in models] + [cell(r[f"{m}_peak_to_peak_deg"]) for m in models]
            + [cell(r[f"{m}_mid_lift_deg"]) for m in models] for r in study.rows]
    print_table(rows, ["error"] + [f"max {m}" for m in models] + [f"p2p {m}" for m in models] + [f"mid-lift {m}" for m in models])
    print(f"\npaper: rod length max {PAPER_CLAIMS['max_rod_length_deg']} deg (largest), WG eccentric max "
          f"{PAPER_CLAIMS['max_wg_eccentricity_deg']} deg (largest eccentric), ring eccentric least")
    for m in models:
        print(f"ranking by max |TE|, {m}: {' > '.join(study.ranking[m]['by_max_abs'])}")
    print()
    fact_rows = []
    for key, label, claim in (
        ("period_ratio_wg_vs_ring_eccentric", "period ratio WG / ring eccentric curves", PAPER_CLAIMS["period_ratio_wg_vs_ring_eccentric"]),
        ("ring_profile_repeats_per_ring_rev", "ring profile curve repeats per ring rev", PAPER_CLAIMS["ring_profile_peaks_per_ring_rev"]),
        ("combined_repeats_per_ring_rev", "combined curve repeats per ring rev", PAPER_CLAIMS["combined_repeats_per_ring_rev"]),
        ("combined_half_wg_rev_correlation", "combined: correlation of the two WG half-revolutions", "identical (2 per WG rev)"),
    ):
        vals = [study.facts[m][key] for m in models]
        fact_rows.append([label] + [f"{v:.3f}" if isinstance(v, float) else str(v) for v in vals] + [str(claim)])
    print_table(fact_rows, ["periodicity fact"] + list(models) + ["Wei 2020 states"])
    print(f"\n{len(files)} figures, {len(study.curves)} curves and summary.json written to {out}/")
    return 0


def cmd_verify(args) -> int:
    """``swingdrive verify``: the linear and paper models against the exact contact solution ([arcsec]).

    Exit 0; 2 on bad input.
    """
    from swingdrive.te.api import ring_revolution
    from swingdrive.te.study import verify

    cfg = load_config_warned(args.config)
    errors = cfg.error_set() if cfg.errors else None
    png_path = plot_path(args.plot)
    ring_revolution(cfg.design, args.step_deg)  # a bad --step-deg is an error before any work starts
    print("verifying the models against the exact contact solution ...", file=sys.stderr)
    ver = verify(cfg.design, errors, step_deg=args.step_deg, combine=args.combine)
    if png_path:
        from swingdrive.plot.te_plots import plot_verification

        plot_verification(ver, png_path)
    if args.json:
        print_json(ver.to_dict())
        return 0
    sizes = ver.sizes_mm
    print(f"linear vs exact, combine {args.combine}: max |difference| [arcsec] by error size [mm]")
    def arcsec(v, fmt):  # no valid point: "-", never "nan" or 0.00; below the model's resolution: 0
        return "-" if v is None or not math.isfinite(v) else format(te_arcsec(math.degrees(v) * 3600 if fmt == "e" else v * 3600), ".2" + fmt)

    rows = [[g] + [arcsec(x, "e") for x in d] + [f"{ver.slopes[g]:.2f}" if ver.slopes[g] else "-"]
            for g, d in ver.linear_vs_exact.items()]
    print_table(rows, ["error"] + [f"{s:.0e}" for s in sizes] + ["slope"])
    print(te_note())
    print("\npaper (Wei 2020, eqs (1)-(27) as printed) vs exact, each error group scaled so that its largest parameter is 0.006 mm:")
    rows = [[g, arcsec(v["exact_peak_to_peak_deg"], "f"), arcsec(v["paper_peak_to_peak_deg"], "f"),
             arcsec(v["max_abs_difference_deg"], "f"),
             f"{v['correlation']:.3f}" if v["correlation"] is not None else "-",
             f"{v['sign_agreement']:.2f}" if v["sign_agreement"] is not None else "-"]
            for g, v in ver.paper_vs_exact.items()]
    print_table(rows, ["error", "exact p2p [\"]", "paper p2p [\"]", "max |diff| [\"]", "correlation", "same sign"])
    none = [g for g, v in ver.paper_vs_exact.items() if not v.get("valid_points", 1)]
    nan_sizes = [g for g, d in ver.linear_vs_exact.items() if not np.all(np.isfinite(d)) and g not in none]
    for g in none:
        print(f"{g}: no valid point (every point of the grid lies in a dwell or has no contact): no result")
    for g in nan_sizes:
        print(f"{g}: no valid point at some error sizes (-): no result there")
    return 0


def register(sub) -> None:
    """Add the ``te``, ``paper`` and ``verify`` commands to ``sub``."""
    p = sub.add_parser("te", help="transmission error of a config over WG angles")
    add_config_argument(p)
    p.add_argument("--model", choices=MODELS, default="linear")
    p.add_argument("--combine", choices=COMBINES, default="loaded",
                   help="loaded: elastic equilibrium at [load] torque (default); rigid: the no-load limit; single: one tooth")
    p.add_argument("--tooth", type=int, default=0, help="tooth followed with --combine single")
    p.add_argument("--wg-angle", default=None, help="comma-separated WG angles [deg]; default one ring revolution")
    p.add_argument("--step-deg", type=float, default=TE_STEP_DEG, help="WG step [deg] of the default grid")
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.add_argument("--csv", default=None, help="write the curve to this CSV file")
    p.add_argument("--plot", default=None, help="write a plot (PNG/SVG/PDF by extension)")
    p.set_defaults(func=cmd_te)

    p = sub.add_parser("paper", help="the paper's study (Wei 2020, sect. 5): Fig. 6a-g, curves, summary")
    p.add_argument("--out", default="paper_study", help="output folder (created)")
    p.add_argument("--models", default=",".join(MODELS), help="comma-separated models")
    p.add_argument("--combine", choices=COMBINES, default="single")
    p.add_argument("--step-deg", type=float, default=PAPER_STUDY_STEP_DEG)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_paper)

    p = sub.add_parser("verify", help="model check: linear vs exact convergence, paper vs exact")
    add_config_argument(p)
    p.add_argument("--combine", choices=LINEAR_COMBINES, default="loaded")
    p.add_argument("--step-deg", type=float, default=MC_STEP_DEG)
    p.add_argument("--plot", default=None, help="log-log convergence plot file")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_verify)
