"""CLI commands about the ideal drive: ``design``, ``kinematics``, ``profile``, ``draw``.

Each handler parses its options, calls the library and prints: a readable table by default,
or with ``--json`` one JSON document on stdout and nothing else (warnings go to stderr).
Angles are in degrees at the command line and in the output, lengths in mm.
"""

from __future__ import annotations

import math

import numpy as np

from swingdrive.cli.common import (
    add_config_argument,
    bounded_number,
    load_config_warned,
    parse_angle_list,
    positive_float,
    print_json,
    print_table,
    warn,
)
from swingdrive.config import load_config
from swingdrive.exceptions import ConfigError, DesignError

CHORD_TOL_RANGE_MM = (1e-6, 1.0)  # [mm] below 1 nm the polylines reach millions of vertices; above 1 mm they are not a profile
DEFAULT_WG_ANGLES = ",".join(str(a) for a in range(0, 361, 15))  # one WG revolution = two tooth cycles


def _fmt(value) -> str:
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, float):
        return "inf" if math.isinf(value) else f"{value:.6g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return str(value)


# --- design -------------------------------------------------------------------------------------

_UNITS = {"distribution_radius": "mm", "rod_length": "mm", "base_radius": "mm", "roller_radius": "mm",
          "swing_coefficient": "rad"}


def _unit(key: str) -> str:
    """Unit of a design-summary quantity ("" if none): from the table above or the key's ``_mm``/``_deg``/``_rad`` ending."""
    if key in _UNITS:
        return _UNITS[key]
    for suffix, unit in (("_mm", "mm"), ("_deg", "deg"), ("_rad", "rad"), ("_Nm", "N·m")):
        if key.endswith(suffix):
            return unit
    return ""



def _check_value(check) -> str:
    if check.value is None or not math.isfinite(check.value):  # no neighbour, no carrying tooth: the message says why
        return "-"
    if check.unit == "":
        return f"{check.value:g}"
    return f"{_fmt(check.value)} {check.unit}"  # full precision here; the report rounds to 4 figures


def cmd_design(args) -> int:
    """``swingdrive design``: derived quantities ([mm], [deg], [N·m]) and design checks of a config.

    Exit 0; 2 on bad input or, with ``--strict``, a failing check.
    """
    from swingdrive.checks import design_checks
    from swingdrive.kinematics import design_summary
    from swingdrive.load import torque_capacity

    cfg = load_config(args.config)
    design = cfg.design
    summary = design_summary(design)
    # the error-free drive's torque capacity under the [load] table (MODEL.md sect. 9)
    summary["torque_capacity_Nm"] = torque_capacity(design, cfg.load)
    checks = design_checks(design)
    failed = [c for c in checks if c.status == "fail"]
    if failed and args.strict:
        rest = f"; also failing: {', '.join(c.name for c in failed[1:])}" if failed[1:] else ""
        raise DesignError(f"{failed[0].name}: {failed[0].message}{rest} (--strict)")
    for message in summary["warnings"]:
        warn(message)
    if args.json:
        print_json({**summary, "checks": [c.to_dict() for c in checks]})
    else:
        print_table([[k, f"{_fmt(v)} {_unit(k)}".rstrip()] for k, v in summary.items() if k != "warnings"],
                    headers=["quantity", "value"])
        print()
        print_table([[c.name, c.status.upper(), _check_value(c), c.limit] for c in checks],
                    headers=["design check", "status", "value", "limit"])
        for c in checks:
            if c.status != "pass":
                print(f"{c.status.upper()}: {c.name}: {c.message}")
    return 0


# --- kinematics ---------------------------------------------------------------------------------


def cmd_kinematics(args) -> int:
    """``swingdrive kinematics``: mesh state of one tooth at the given WG angles [deg] (lengths [mm]).

    Exit 0; 2 on bad input.
    """
    from swingdrive.kinematics import mesh_state

    design = load_config_warned(args.config).design
    zb = design.movable_teeth
    if not 0 <= args.tooth < zb:
        raise ConfigError(f"--tooth={args.tooth}: must be in [0, {zb - 1}] (movable_teeth = {zb})")
    wg_deg = parse_angle_list(args.wg_angle, "--wg-angle")
    state = mesh_state(design, np.radians(wg_deg), [args.tooth])
    i_h, i_k = state.i_H[:, 0], state.i_K[:, 0]
    dwell = state.dwell[:, 0]
    points = []
    for k, a in enumerate(wg_deg):
        u = state.phase[k, 0]
        points.append(
            {
                "wg_angle_deg": float(a),
                "ring_angle_deg": float(a / design.signed_ratio),
                "phase_deg": float(np.degrees(u)),
                "cycle_phase_deg": float(np.degrees(np.mod(u, 2.0 * np.pi))),
                "beta_deg": float(np.degrees(state.beta[k, 0])),
                "O2": state.O2[k, 0],
                "O1": state.O1[k, 0],
                "M": state.M[k, 0],
                "N": state.N[k, 0],
                "n_H": state.n_H[k, 0],
                "n_K": state.n_K[k, 0],
                "OR": float(state.OR[k, 0]),
                "O2U": float(state.O2U[k, 0]),
                "OT": float(state.OT[k, 0]),
                "O2V": float(state.O2V[k, 0]),
                "i_H": None if dwell[k] else float(i_h[k]),
                "i_K": None if dwell[k] else float(i_k[k]),
                "pressure_angle_wg_deg": float(np.degrees(state.pressure_angle_wg[k, 0])),
                "pressure_angle_ring_deg": float(np.degrees(state.pressure_angle_ring[k, 0])),
                "interval": "lift" if state.lift[k, 0] else "return",
                "dwell": bool(dwell[k]),
            }
        )
    if args.json:
        print_json({"tooth": args.tooth, "movable_teeth": zb, "ratio": design.signed_ratio, "points": points})
        return 0
    headers = ["wg_deg", "phase_deg", "beta_deg", "O1_x", "O1_y", "OR", "O2U", "OT", "O2V", "i_H", "i_K", "i_H*i_K", "press_wg", "press_ring", "interval"]
    rows = []
    for p in points:
        prod = "-" if p["i_H"] is None else f"{p['i_H'] * p['i_K']:.6f}"
        rows.append(
            [f"{p['wg_angle_deg']:g}", f"{p['phase_deg']:.2f}", f"{p['beta_deg']:.4f}", f"{p['O1'][0]:.4f}", f"{p['O1'][1]:.4f}",
             f"{p['OR']:.4f}", f"{p['O2U']:.4f}", f"{p['OT']:.4f}", f"{p['O2V']:.4f}",
             "-" if p["i_H"] is None else f"{p['i_H']:.4f}", "-" if p["i_K"] is None else f"{p['i_K']:.4f}", prod,
             f"{p['pressure_angle_wg_deg']:.2f}", f"{p['pressure_angle_ring_deg']:.2f}", p["interval"]]
        )
    print(f"tooth {args.tooth} of {zb}; lengths mm, angles deg; i_H, i_K undefined (-) at dwell points")
    print_table(rows, headers=headers)
    return 0


# --- profile ------------------------------------------------------------------------------------


def cmd_profile(args) -> int:
    """``swingdrive profile``: export the actual profiles as CSV, DXF or SVG within ``--chord-tol`` [mm].

    Exit 0; 2 on bad input.
    """
    from swingdrive.io.export import EXPORT_FORMATS, export_profiles

    fmt = args.format
    if fmt is None:
        fmt = args.out.rsplit(".", 1)[-1].lower() if "." in args.out else ""
        if fmt not in EXPORT_FORMATS:
            raise ConfigError(f"--out={args.out!r}: give --format csv|dxf|svg or a file ending in .csv, .dxf or .svg")
    tol = positive_float(args.chord_tol, "--chord-tol", "mm")
    lo, hi = CHORD_TOL_RANGE_MM
    if not lo <= tol <= hi:
        raise ConfigError(f"--chord-tol={args.chord_tol!r}: must lie in [{lo:g}, {hi:g}] mm")
    design = load_config(args.config).design
    result = export_profiles(design, args.out, fmt=fmt, member=args.member, chord_tol=tol)
    if args.json:
        print_json(result)
    else:
        print(f"wrote {result['file']} ({result['format']}, chord tolerance {tol:g} mm)")
        print_table(
            [[m, v["vertices"], f"{v['max_chord_deviation_mm']:.3g}"] for m, v in result["members"].items()],
            headers=["member", "vertices", "max chord deviation [mm]"],
        )
    return 0


# --- draw ---------------------------------------------------------------------------------------


def cmd_draw(args) -> int:
    """``swingdrive draw``: picture (PNG/SVG) of the drive at one WG angle [deg], or of the profiles.

    Exit 0; 2 on bad input.
    """
    import matplotlib.pyplot as plt

    from swingdrive.plot.drawing import plot_drive, plot_profiles, save_figure

    if not args.out.lower().endswith((".png", ".svg")):
        raise ConfigError(f"--out={args.out!r}: the extension must be .png or .svg")
    angle = parse_angle_list(args.wg_angle, "--wg-angle")
    if angle.size != 1:
        raise ConfigError(f"--wg-angle={args.wg_angle!r}: give one angle in degrees")
    design = load_config_warned(args.config).design
    fig = plot_profiles(design) if args.profiles else plot_drive(design, math.radians(float(angle[0])))
    try:
        save_figure(fig, args.out, dpi=args.dpi, where="--out")
    finally:
        plt.close(fig)
    if args.json:
        print_json({"file": args.out, "wg_angle_deg": float(angle[0]), "what": "profiles" if args.profiles else "drive"})
    else:
        print(f"wrote {args.out}")
    return 0


def register(subparsers) -> None:
    """Add the ``design``, ``kinematics``, ``profile`` and ``draw`` commands to ``subparsers``."""
    p = subparsers.add_parser("design", help="check a design and report its derived quantities and undercut")
    add_config_argument(p)
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.add_argument("--strict", action="store_true", help="exit 2 if any design check fails (coverage, self-locking, undercut, ...)")
    p.set_defaults(func=cmd_design)

    p = subparsers.add_parser("kinematics", help="mesh state of one tooth at given WG angles")
    add_config_argument(p)
    p.add_argument("--tooth", type=int, default=0, help="tooth index j in [0, movable_teeth) (default 0)")
    p.add_argument("--wg-angle", default=DEFAULT_WG_ANGLES, help="comma-separated WG angles [deg] (default 0,15,...,360)")
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.set_defaults(func=cmd_kinematics)

    p = subparsers.add_parser("profile", help="export the actual profiles (CSV, DXF, SVG)")
    add_config_argument(p)
    p.add_argument("--format", choices=("csv", "dxf", "svg"), default=None, help="file format (default: from --out extension)")
    p.add_argument("--out", required=True, help="output file")
    p.add_argument("--chord-tol", default="0.001", help="largest chord deviation from the true curve [mm] (default 0.001)")
    p.add_argument("--member", choices=("wg", "ring", "both"), default="both", help="which profile (default both)")
    p.add_argument("--json", action="store_true", help="machine-readable summary on stdout")
    p.set_defaults(func=cmd_profile)

    p = subparsers.add_parser("draw", help="picture of the assembled drive at a WG angle (PNG or SVG)")
    add_config_argument(p)
    p.add_argument("--wg-angle", default="0", help="WG angle [deg] (default 0)")
    p.add_argument("--out", required=True, help="output file, .png or .svg")
    p.add_argument("--profiles", action="store_true", help="draw the profiles in their body frames instead of the drive")
    p.add_argument("--dpi", type=bounded_number("--dpi", integer=True, minimum=10, maximum=2400, unit="dots per inch"), default=150, help="resolution of a PNG [dots per inch] (default 150)")
    p.add_argument("--json", action="store_true", help="machine-readable summary on stdout")
    p.set_defaults(func=cmd_draw)
