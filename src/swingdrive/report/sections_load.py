"""Report section of the loaded drive (:mod:`swingdrive.load`, MODEL.md sect. 9).

Shows the datasheet of :func:`swingdrive.load.datasheet` at the config's ``[load]`` table: the
torque-angle curve, the load sharing (ring contact force of every tooth over a revolution), the
contact pressure over the cycle against the allowable, and the datasheet figures; adds to the
results summary the contact pressure at the working torque against the allowable and the torque
capacity against the rated torque.

Datasheet table: if the library offers its own table of the datasheet
(``swingdrive.rig.datasheet.datasheet_table``, issue 10), that is used; otherwise
:func:`datasheet_rows` below. :func:`_datasheet_table` is the one hook to switch over.
"""

from __future__ import annotations

from swingdrive.exceptions import ConfigError
from swingdrive.report import figures as F
from swingdrive.report.blocks import Figure, Para, Requirement, Section, Table
from swingdrive.report.names import num


def datasheet_rows(ds) -> list:
    """``[quantity, value]`` rows of a :class:`~swingdrive.load.Datasheet` (plain names, units)."""
    src = "given ([load].rated_torque)" if ds.rated_torque_source == "rated_torque" else "the torque capacity"
    return [
        ["Working torque T", f"{num(ds.load_torque_Nm)} N·m"],
        [f"Rated torque T_R ({src})", f"{num(ds.rated_torque_Nm)} N·m"],
        ["Torque capacity (max. Hertz pressure = allowable)", f"{num(ds.torque_capacity_Nm)} N·m"],
        ["Lost motion at ±3 % T_R, worst WG position", f"{num(ds.lost_motion_arcmin)} arcmin"],
        ["Lost motion at ±3 % T_R, mean over positions", f"{num(ds.lost_motion_mean_arcmin)} arcmin"],
        ["Torsional rigidity, 50-100 % T_R (mean)", f"{num(ds.rigidity_Nm_per_arcmin)} N·m/arcmin"],
        ["Torsional rigidity, lowest WG position", f"{num(ds.rigidity_min_Nm_per_arcmin)} N·m/arcmin"],
        ["Backlash (zero-torque free play)", f"{num(ds.backlash_arcmin)} arcmin"],
        ["Preload: largest contact force at zero torque", f"{num(ds.preload_N)} N"],
        ["Loaded TE at T: mean wind-up", f"{num(ds.loaded_te_windup_arcsec)} arcsec"],
        ["Loaded TE at T: ripple (peak-to-peak)", f"{num(ds.loaded_te_ripple_arcsec)} arcsec"],
        ["Max. Hertz pressure at T, ring / WG", f"{num(ds.max_pressure_ring_MPa)} / {num(ds.max_pressure_wg_MPa)} MPa"],
        ["Max. Hertz pressure at T_R, ring / WG", f"{num(ds.max_pressure_ring_rated_MPa)} / {num(ds.max_pressure_wg_rated_MPa)} MPa"],
        ["Allowable Hertz pressure", f"{num(ds.allowable_pressure_MPa)} MPa"],
        ["Teeth carrying at T (fewest - most)", f"{int(ds.teeth_loaded.min())} - {int(ds.teeth_loaded.max())}"],
        # with preload the teeth push against each other, so one tooth's torque can exceed the transmitted torque
        ["Largest torque on one tooth / transmitted torque", num(float(ds.torque_share.max()))],
    ]


def _datasheet_table(cfg, spec, errors, model, ds):
    """``(headers, rows, widths)`` of the datasheet table of :func:`swingdrive.rig.datasheet.datasheet_table`
    (predicted, measured and spec columns), so that the report, the web app and ``swingdrive datasheet``
    state the same rows."""
    from swingdrive.rig import datasheet as lib

    t = lib.datasheet_table(cfg.design, spec, errors, model=model, rated_torque_Nm=ds.rated_torque_Nm)
    rows = [[str(c) if c is not None else "" for c in r] for r in lib.table_rows(t)]
    if not rows:
        return ["quantity", "value"], datasheet_rows(ds), [5, 3]
    heads = list(lib.HEADERS)
    widths = [3.2, 1.4, 1.3, 1.3, 1.2, 1.1, 1.1, 2.4][:len(heads)] + [1.5] * max(0, len(heads) - 8)
    for r in rows:  # pass / FAIL columns in the report's words
        for k, h in enumerate(heads):
            if h.endswith("vs spec") and r[k]:
                r[k] = r[k].upper()
    # columns empty in every row (no measurement, no spec given) are left out
    keep = [k for k in range(len(heads)) if k == 0 or any(r[k] not in ("", "-") for r in rows)]
    return [heads[k] for k in keep], [[r[k] for k in keep] for r in rows], [widths[k] for k in keep]


def loaded_section(load, cfg, errors, opts, req):
    from swingdrive.checks import design_checks

    uncovered = [c.name for c in design_checks(cfg.design) if c.name.startswith("contact coverage") and c.status == "fail"]
    if uncovered:  # no tooth carries at some angle: the equilibrium does not exist there
        note = (f"Loaded drive omitted: the design fails {' and '.join(uncovered)} (see the design checks), so at some "
                f"WG angle no tooth can carry the torque and the loaded equilibrium does not exist.")
        return Section("loaded", "Loaded drive", [Para(note, "note")], note=note)
    spec = cfg.load if cfg.load is not None else load.LoadSpec()
    model = opts.model
    sec = Section("loaded", "Loaded drive")
    note = ""
    try:
        ds = load.datasheet(cfg.design, spec, errors, model=model)
    except ConfigError as exc:
        if spec.rated_torque is not None or "no torque capacity" not in str(exc):
            raise
        # no capacity (the errors' preload alone exceeds the allowable pressure): the datasheet at the working torque
        import dataclasses

        ds = load.datasheet(cfg.design, dataclasses.replace(spec, rated_torque=spec.torque), errors, model=model)
        note = (f"The drive has no torque capacity: the preload of its errors alone exceeds the allowable pressure. "
                f"The datasheet below takes the working torque {num(spec.torque)} N·m as the rated torque.")
    sec.blocks.append(Para(
        f"Elastic quasi-static equilibrium of all teeth (MODEL.md sect. 9, docs/load.md): {ds.contact_law} contact law, "
        f"per-tooth kinematic TE from the {model} model with the errors of the TE section, working torque "
        f"{num(ds.load_torque_Nm)} N·m, rated torque {num(ds.rated_torque_Nm)} N·m. Without friction the curve has no "
        f"hysteresis beyond the backlash."))
    if note:
        sec.blocks.append(Para(note, "warning"))
    for w in ds.warnings:
        sec.blocks.append(Para(f"Warning: {w}", "warning"))
    heads, rows, widths = _datasheet_table(cfg, spec, errors, model, ds)
    sec.blocks.append(Table("Datasheet of the loaded drive", heads, rows, widths=widths,
                            status_col=heads.index("predicted vs spec") if "predicted vs spec" in heads else None))
    sec.blocks.append(Figure(F.torque_angle_figure(ds), "Torque-angle curve from -T_R to +T_R (wind-up averaged over the "
                                                        "WG positions); the band is ±3 % of T_R, where lost motion is read."))
    sec.blocks.append(Figure(F.load_sharing_figure(ds, cfg.design),
                             f"Load sharing at the working torque {num(ds.load_torque_Nm)} N·m: ring contact force of each "
                             f"tooth over a ring revolution (gaps: the tooth carries nothing)."))
    sec.blocks.append(Figure(F.pressure_figure(ds, cfg.design),
                             "Largest Hertz contact pressure over the teeth at the ring and at the wave generator over a ring "
                             "revolution, at the working torque, against the allowable pressure."))
    p_max = max(ds.max_pressure_ring_MPa, ds.max_pressure_wg_MPa)
    req.append(Requirement(f"Loaded: max. Hertz pressure at the working torque {num(ds.load_torque_Nm)} N·m",
                           f"≤ {ds.allowable_pressure_MPa:g} MPa (allowable)", f"{num(p_max)} MPa",
                           "pass" if p_max <= ds.allowable_pressure_MPa else "fail"))
    if spec.rated_torque is not None:
        req.append(Requirement("Loaded: torque capacity", f"≥ {spec.rated_torque:g} N·m (rated torque)",
                               f"{num(ds.torque_capacity_Nm)} N·m",
                               "pass" if ds.torque_capacity_Nm >= spec.rated_torque else "fail"))
    req.append(Requirement("Loaded: lost motion (±3 % T_R)", "no limit given", f"{num(ds.lost_motion_arcmin)} arcmin", "info"))
    req.append(Requirement("Loaded: torsional rigidity", "no limit given", f"{num(ds.rigidity_Nm_per_arcmin)} N·m/arcmin", "info"))
    return sec
