"""CLI: ``load`` (the drive's equilibrium under a torque) and ``stiffness`` (datasheet figures).

Both read ``[design]``, ``[errors]`` and ``[load]`` of a config (MODEL.md sect. 9, ``docs/load.md``).
A torque beyond the torque capacity, or a preload whose Hertz pressure exceeds the allowable,
warns on stderr; ``--strict`` refuses instead (exit 2).
"""

from __future__ import annotations

import numpy as np

from swingdrive.cli.common import (
    add_config_argument,
    bounded_number,
    load_config_warned,
    parse_angle_list,
    plot_path,
    print_json,
    print_table,
    warn,
)
from swingdrive.constants import MODELS  # noqa: E402
from swingdrive.exceptions import ConfigError

DEFAULT_LOAD_STEP_DEG = 2.0  # WG step of `load` over one ring revolution: 1080 points, ~18 per mesh period


def _errors_of(cfg):
    return cfg.error_set() if cfg.errors else None


def _report(messages, strict: bool) -> None:
    """Warn on stderr, or with ``--strict`` refuse with the first message."""
    for message in messages:
        if strict:
            raise ConfigError(f"{message} (--strict)")
        warn(message)


def _checks(design, load, errors, model, torque):
    """Warnings for a torque beyond the capacity and a preload above the allowable pressure."""
    from swingdrive.load import datasheet_positions, solve_load, torque_capacity

    out = []
    phi = datasheet_positions(design)
    capacity = torque_capacity(design, load, errors, model, wg_angle=phi)
    zero = solve_load(design, load, phi, [0.0], errors, model)
    p_pre = float(np.maximum(zero.pressure_ring.max(), zero.pressure_wg.max()))
    if p_pre > load.allowable_pressure:
        out.append(f"preload: the Hertz pressure at zero torque, {p_pre:.0f} MPa, exceeds "
                   f"[load].allowable_pressure={load.allowable_pressure:g} MPa")
    if abs(torque) > capacity:
        out.append(f"torque={torque:g} N·m: beyond the torque capacity {capacity:.4g} N·m (maximum Hertz pressure "
                   f"above [load].allowable_pressure={load.allowable_pressure:g} MPa)")
    return capacity, p_pre, out


def _fnum(v, fmt="{:.4g}"):
    return "-" if v is None or not np.isfinite(v) else fmt.format(v)


def cmd_load(args) -> int:
    """``swingdrive load``: equilibrium of the loaded drive at one torque [N·m].

    Ring deviation [arcsec], stiffness [N·m/arcmin], forces [N], Hertz pressures [MPa]. Exit 0; 2 on bad
    input or, with ``--strict``, a torque beyond capacity or a preload above the allowable.
    """
    from swingdrive.load import solve_load
    from swingdrive.te.api import ring_revolution

    cfg = load_config_warned(args.config)
    design, load = cfg.design, cfg.load
    errors = _errors_of(cfg)
    torque = load.torque if args.torque is None else args.torque
    if args.wg_angle is not None and args.step_deg is not None:
        raise ConfigError("--wg-angle and --step-deg: give one of them, not both")
    phi = (np.radians(parse_angle_list(args.wg_angle)) if args.wg_angle is not None
           else ring_revolution(design, args.step_deg or DEFAULT_LOAD_STEP_DEG))
    capacity, p_pre, messages = _checks(design, load, errors, args.model, torque)
    _report(messages, args.strict)
    sol = solve_load(design, load, phi, [torque], errors, args.model)
    ok = sol.converged[:, 0]
    dev = sol.dtheta_arcsec[:, 0]
    stiff = sol.stiffness_Nm_per_arcmin[:, 0]
    good = dev[ok]
    summary = {
        "model": args.model, "contact_law": load.contact_law, "points": len(phi), "solved_points": int(ok.sum()),
        "deviation_mean_arcsec": float(good.mean()) if good.size else None,
        "deviation_min_arcsec": float(good.min()) if good.size else None,
        "deviation_max_arcsec": float(good.max()) if good.size else None,
        "deviation_ripple_arcsec": float(np.ptp(good)) if good.size else None,
        "stiffness_min_Nm_per_arcmin": float(stiff[ok].min()) if good.size else None,
        "stiffness_mean_Nm_per_arcmin": float(stiff[ok].mean()) if good.size else None,
        "teeth_loaded_min": int(sol.teeth_loaded[:, 0].min()), "teeth_loaded_max": int(sol.teeth_loaded[:, 0].max()),
        "max_pressure_wg_MPa": float(sol.pressure_wg.max()), "max_pressure_ring_MPa": float(sol.pressure_ring.max()),
        "allowable_pressure_MPa": float(load.allowable_pressure), "torque_capacity_Nm": capacity,
        "preload_pressure_MPa": p_pre, "warnings": messages,
    }
    if args.json:
        points = []
        for i, p in enumerate(phi):
            teeth = [{"tooth": int(j), "force_wg_N": float(sol.force_wg[i, 0, k]), "force_ring_N": float(sol.force_ring[i, 0, k]),
                      "pressure_wg_MPa": float(sol.pressure_wg[i, 0, k]), "pressure_ring_MPa": float(sol.pressure_ring[i, 0, k]),
                      "half_width_wg_mm": float(sol.half_width_wg[i, 0, k]),
                      "half_width_ring_mm": float(sol.half_width_ring[i, 0, k]),
                      "radius_wg_mm": float(sol.radius_wg[i, k]), "radius_ring_mm": float(sol.radius_ring[i, k]),
                      "loaded": bool(sol.loaded[i, 0, k])}
                     for k, j in enumerate(sol.teeth)]
            points.append({"wg_angle_deg": float(np.degrees(p)),
                           "deviation_arcsec": float(dev[i]) if ok[i] else None,
                           "input_torque_Nm": float(sol.input_torque[i, 0]) if ok[i] else None,
                           "stiffness_Nm_per_arcmin": float(stiff[i]) if ok[i] else None,
                           "teeth_loaded": int(sol.teeth_loaded[i, 0]), "teeth": teeth})
        print_json({"torque_Nm": float(torque), "points": points, "summary": summary})
        return 0
    print(f"loaded drive at {torque:g} N·m: model {args.model}, contact law {load.contact_law}, "
          f"face width {load.face_width:g} mm ({len(phi)} WG positions)")
    rows = [
        ["ring deviation, mean", _fnum(summary["deviation_mean_arcsec"], "{:.3f}"), "arcsec (negative = ring behind)"],
        ["ring deviation, ripple (p-p)", _fnum(summary["deviation_ripple_arcsec"], "{:.3f}"), "arcsec"],
        ["tangent stiffness, min / mean", f"{_fnum(summary['stiffness_min_Nm_per_arcmin'], '{:.2f}')} / "
                                          f"{_fnum(summary['stiffness_mean_Nm_per_arcmin'], '{:.2f}')}", "N·m/arcmin"],
        ["teeth carrying, min / max", f"{summary['teeth_loaded_min']} / {summary['teeth_loaded_max']}", ""],
        ["max Hertz pressure, WG / ring", f"{summary['max_pressure_wg_MPa']:.0f} / {summary['max_pressure_ring_MPa']:.0f}",
         f"MPa (allowable {load.allowable_pressure:g})"],
        ["torque capacity", _fnum(capacity, "{:.4g}"), "N·m"],
        ["preload pressure", f"{p_pre:.0f}", "MPa at zero torque"],
    ]
    if not ok.all():
        rows.append(["unsolved points", f"{int((~ok).sum())}", "no tooth can carry this torque there"])
    print_table(rows, ["quantity", "value", "unit / note"])
    if len(phi) <= 40:
        print()
        print_table([[f"{np.degrees(p):.2f}", _fnum(dev[i] if ok[i] else None, "{:.3f}"),
                      _fnum(sol.input_torque[i, 0] if ok[i] else None, "{:.4f}"), _fnum(stiff[i] if ok[i] else None, "{:.2f}"),
                      f"{int(sol.teeth_loaded[i, 0])}", f"{sol.force_ring[i, 0].max():.1f}",
                      f"{max(sol.pressure_wg[i, 0].max(), sol.pressure_ring[i, 0].max()):.0f}"]
                     for i, p in enumerate(phi)],
                    ["WG [deg]", "deviation [\"]", "T_in [N·m]", "K [N·m/arcmin]", "teeth", "max P_K [N]", "max p0 [MPa]"])
    else:
        print("(per-position and per-tooth values: --json, or --wg-angle with at most 40 angles for a table)")
    return 0


def cmd_stiffness(args) -> int:
    """``swingdrive stiffness``: datasheet of the loaded drive (torque-angle curve, lost motion, rigidity).

    Lost motion and backlash [arcmin], rigidity [N·m/arcmin], capacity [N·m]. Exit 0; 2 on bad
    input or, with ``--strict``, a datasheet warning.
    """
    from swingdrive.load import datasheet

    cfg = load_config_warned(args.config)
    design, load = cfg.design, cfg.load
    errors = _errors_of(cfg)
    png = plot_path(args.plot)
    phi = np.radians(parse_angle_list(args.wg_angle)) if args.wg_angle is not None else None
    ds = datasheet(design, load, errors, args.model, wg_angle=phi, n_torque=args.n_torque)
    _report(ds.warnings, args.strict)
    if png:
        import matplotlib.pyplot as plt

        from swingdrive.plot import save_figure
        from swingdrive.plot.load_plots import plot_torque_angle

        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        plot_torque_angle(ds.curve, ax, rated_torque=ds.rated_torque_Nm)
        ax.set_title(f"torque-angle curve, lost motion {ds.lost_motion_arcmin:.3f}', "
                     f"rigidity {ds.rigidity_Nm_per_arcmin:.1f} N·m/arcmin")
        fig.tight_layout()
        save_figure(fig, png, dpi=130, where="--plot", tight=False, close=True, formats=None)
    d = ds.to_dict()
    if args.json:
        summary = {k: v for k, v in d.items() if k not in ("curve", "points", "load_sharing", "loaded_te_arcsec")}
        print_json({"rated_torque_Nm": ds.rated_torque_Nm, "points": d["points"], "summary": summary,
                    "curve": d["curve"]})
        return 0
    print(f"datasheet of the loaded drive: model {args.model}, contact law {load.contact_law}, "
          f"{len(ds.wg_angle)} WG positions")
    rows = [
        ["rated torque T_R", f"{ds.rated_torque_Nm:.4g}", f"N·m ({ds.rated_torque_source.replace('_', ' ')})"],
        ["torque capacity", f"{ds.torque_capacity_Nm:.4g}", f"N·m (max p0 = {ds.allowable_pressure_MPa:g} MPa)"],
        ["lost motion (±3 % T_R), max / mean", f"{ds.lost_motion_arcmin:.4f} / {ds.lost_motion_mean_arcmin:.4f}", "arcmin"],
        ["torsional rigidity (50-100 % T_R), mean / min",
         f"{ds.rigidity_Nm_per_arcmin:.2f} / {ds.rigidity_min_Nm_per_arcmin:.2f}", "N·m/arcmin"],
        ["backlash, max", f"{ds.backlash_arcmin:.4f}", "arcmin"],
        ["preload, max contact force", f"{ds.preload_N:.1f}", f"N (p0 {ds.preload_pressure_MPa:.0f} MPa)"],
        [f"loaded TE at {ds.load_torque_Nm:g} N·m: wind-up / ripple",
         f"{ds.loaded_te_windup_arcsec:.3f} / {ds.loaded_te_ripple_arcsec:.3f}", "arcsec"],
        ["teeth carrying, min / max", f"{int(ds.teeth_loaded.min())} / {int(ds.teeth_loaded.max())}", ""],
        [f"max Hertz pressure at {ds.load_torque_Nm:g} N·m, WG / ring",
         f"{ds.max_pressure_wg_MPa:.0f} / {ds.max_pressure_ring_MPa:.0f}", "MPa"],
        ["max Hertz pressure at T_R, WG / ring", f"{ds.max_pressure_wg_rated_MPa:.0f} / {ds.max_pressure_ring_rated_MPa:.0f}",
         "MPa"],
    ]
    print_table(rows, ["figure", "value", "unit / note"])
    if png:
        print(f"torque-angle curve written to {png}")
    return 0


def register(sub) -> None:
    """Add the ``load`` and ``stiffness`` commands to ``sub``."""
    torque = bounded_number("--torque", unit="N·m")
    p = sub.add_parser("load", help="equilibrium of the loaded drive: deviation, forces, Hertz pressures, stiffness")
    add_config_argument(p)
    p.add_argument("--torque", type=torque, default=None,
                   help="transmitted torque [N·m], > 0 drives the ring forward (default [load] torque, 20)")
    p.add_argument("--wg-angle", default=None, help="comma-separated WG angles [deg]")
    p.add_argument("--step-deg", type=bounded_number("--step-deg", unit="deg", minimum=0.0, min_inclusive=False),
                   default=None, help=f"WG step [deg] over one ring revolution (default {DEFAULT_LOAD_STEP_DEG:g})")
    p.add_argument("--model", choices=MODELS, default="exact", help="per-tooth TE model of the errors (default exact)")
    p.add_argument("--strict", action="store_true", help="refuse a torque beyond capacity or a preload above the allowable")
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.set_defaults(func=cmd_load)

    p = sub.add_parser("stiffness", help="datasheet: torque-angle curve, lost motion, rigidity, backlash, capacity")
    add_config_argument(p)
    p.add_argument("--wg-angle", default=None, help="comma-separated WG positions [deg] (default 36 positions)")
    p.add_argument("--model", choices=MODELS, default="exact", help="per-tooth TE model of the errors (default exact)")
    p.add_argument("--n-torque", type=bounded_number("--n-torque", integer=True, minimum=3, maximum=100001), default=81,
                   help="torque levels of the curve from -T_R to +T_R (default 81)")
    p.add_argument("--plot", default=None, help="write the torque-angle curve (PNG/SVG/PDF by extension)")
    p.add_argument("--strict", action="store_true", help="refuse a torque beyond capacity or a preload above the allowable")
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.set_defaults(func=cmd_stiffness)
