"""The page's views: design checks and TE in one request, the first-order model's range check, the paper's
figures, the loaded drive's datasheet, and Plotly.js for the charts.

One of the routers of :func:`swingdrive.web.app.create_app`; request parsing, options and the JSON
answers are :mod:`swingdrive.web.common`'s. What the page needs beyond the basic endpoints
(:mod:`swingdrive.web.routes_drive`), and why it is here:

* ``/vendor/plotly.min.js``: Plotly.js from the installed ``plotly`` wheel (its package data), so
  the charts work offline; no CDN.
* ``POST /api/view``: design summary, design checks and TE curves in one request (the page's
  update after an edit). The TE table adds the mean offset and the rms to the peak-to-peak, the
  combined curve's order spectrum (orders per ring revolution, :func:`te_metrics` of the tolerance
  module), and the linear model's range check (see :func:`first_order_check`). Option ``groups``
  (``"combined"`` or ``"all"``) lets the page draw the combined curve of a slow ``exact`` model first.
* Values below :data:`RESOLUTION_ARCSEC` are round-off, not results: they are sent as 0 and the
  response states the resolution once.
* ``POST /api/paper``: the paper's figures (Wei 2020, Fig. 6a-g) in arc-seconds with the values the
  paper states.
* ``GET /api/features``, ``POST /api/load``: the loaded drive's datasheet (:func:`swingdrive.load.datasheet`).

The TOML config files are :mod:`swingdrive.web.routes_config`'s, the studies
:mod:`swingdrive.web.routes_study`'s, the rig uploads :mod:`swingdrive.web.routes_rig`'s.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from fastapi import APIRouter, Body, Request
from fastapi.responses import FileResponse

from swingdrive.constants import ARCSEC_PER_RAD
from swingdrive.exceptions import ConfigError
from swingdrive.report import data as D
from swingdrive.web.common import (
    RESOLUTION_ARCSEC,
    below_resolution,
    choice,
    curve,
    errors_of,
    group_label,
    load_spec_of,
    ok,
    options_of,
    te_options,
)

SPECTRUM_MAX_ORDERS = 1200  # orders per ring revolution sent (the loaded paper drive's TE sits at 60, 120, ... 600)
# The first-order model's range check (POST /api/first-order, asked by the page after the chart is
# drawn): the combined TE is solved with `exact` too and the largest difference reported, the check
# `swingdrive verify` makes, on the user's own errors, tooth by tooth. The difference grows as the
# square of the error (MODEL.md sect. 6), i.e. relative to the TE as the error.
FIRST_ORDER_WARN = 0.25  # warn (and offer exact) above 25 % of the exact peak-to-peak; state the figure below
MAX_CHECK_POINTS = 720  # WG angles of the exact comparison (every 3 deg of a 2160-point ring revolution)

router = APIRouter()


# --- the plotting library --------------------------------------------------------------------------


def plotly_js_path() -> Path:
    """plotly.min.js from the installed ``plotly`` wheel (``plotly/package_data/plotly.min.js``)."""
    try:
        path = Path(str(resources.files("plotly") / "package_data" / "plotly.min.js"))
    except ModuleNotFoundError:
        raise ConfigError("plotly is not installed (pip install plotly): the charts need its plotly.min.js") from None
    if not path.is_file():
        raise ConfigError(f"plotly.min.js not found in the plotly package ({path})")
    return path


@router.get("/vendor/plotly.min.js", include_in_schema=False)
def plotly_js():
    """``GET /vendor/plotly.min.js``: the installed wheel's Plotly.js, cacheable for a day (the charts work offline)."""
    return FileResponse(plotly_js_path(), media_type="application/javascript",
                        headers={"Cache-Control": "public, max-age=86400"})


# --- design checks ---------------------------------------------------------------------------------


def design_checks(design, summary: dict) -> tuple[list[dict], str]:
    """``[{name, status, value, limit, message}]`` and where they came from.

    The library's rules (:func:`swingdrive.checks.design_checks`); ``summary`` is unused here and
    kept for the callers' signature.
    """
    from swingdrive import checks as mod

    out = []
    for c in mod.design_checks(design):
        d = c.to_dict()
        out.append({k: d.get(k) for k in ("name", "status", "value", "limit", "message", "unit") if k in d})
    return out, "swingdrive.checks"


def te_view(design, errors, o: dict, groups: str = "all") -> dict:
    """Curves, table (mean, peak-to-peak, max |TE|, rms [arcsec]) and the combined order spectrum."""
    from swingdrive.analysis.tolerance import te_metrics
    from swingdrive.te import transmission_error

    if groups == "combined":
        active = D.active_groups(errors)
        results = {"combined": transmission_error(design, errors, **o)} if active else {}
    else:
        results = D.te_by_group(design, errors, **o)
    curves, table = [], []
    spectrum = None
    for name, res in results.items():
        c = curve(res, name, group_label(name))
        small = res.valid.any() and res.max_abs() * ARCSEC_PER_RAD < RESOLUTION_ARCSEC
        c["y"] = below_resolution(c["y"]) if not small else np.where(np.isnan(c["y"]), np.nan, 0.0)
        c["below_resolution"] = bool(small)
        curves.append(c)
        if res.valid.any():
            m = te_metrics(res.te, res.valid, res.ring_angle, ())
            row = {k: float(below_resolution(m[k] * ARCSEC_PER_RAD)) for k in ("mean", "peak_to_peak", "max_abs", "rms")}
        else:
            row = dict.fromkeys(("mean", "peak_to_peak", "max_abs", "rms"))
        table.append({"name": name, "label": group_label(name), **{f"{k}_arcsec": v for k, v in row.items()},
                      "valid_fraction": float(np.mean(res.valid))})
    comb = results.get("combined")
    full_rev = comb is not None and math.isclose(float(np.ptp(comb.ring_angle)) + float(np.diff(comb.ring_angle[:2])[0]) if comb.ring_angle.size > 1 else 0.0,
                                                 2 * math.pi, rel_tol=1e-6)
    if comb is not None and comb.valid.any() and full_rev:
        n = comb.te.size
        orders = tuple(range(1, min(SPECTRUM_MAX_ORDERS, n // 2 - 1) + 1))
        amp = below_resolution(te_metrics(comb.te, comb.valid, comb.ring_angle, orders)["orders"] * ARCSEC_PER_RAD)
        big = np.nonzero(amp >= 1e-3 * amp.max())[0] if amp.max() > 0 else np.zeros(0, int)
        spectrum = {"orders": list(orders), "amplitude_arcsec": amp,
                    "max_significant_order": int(orders[big[-1]]) if big.size else None,
                    "mesh_order": design.ring_teeth, "wg_order": abs(design.signed_ratio)}
    return {"options": o, "curves": curves, "table": table, "spectrum": spectrum, "resolution_arcsec": RESOLUTION_ARCSEC,
            "groups": groups, "message": "" if curves else "every error is zero: the drive has no transmission error"}


def largest_error_mm(errors) -> float:
    """The size of an error set: its largest parameter in absolute value [mm].

    Parameters
    ----------
    errors : ErrorSet
        The component errors [mm, rad].

    Returns
    -------
    float
        The largest |value| [mm] of the parameter vector (:meth:`~swingdrive.te.errors.ErrorSet.to_vector`:
        eccentricity and WG-harmonic components x/y, profile constant, rod lengths, ring form, radial and
        pitch errors); 1.0 for a measured WG profile table, which has no finite parameter set.
    """
    from swingdrive.te.study import largest_parameter

    return largest_parameter(errors)


def first_order_check(design, errors, o: dict) -> dict | None:
    """Linear (or paper) against exact for these errors: the largest difference of the teeth's TE.

    The first-order models linearise each tooth's kinematic TE in the errors, dropping the terms of
    the square of the error (MODEL.md sect. 6; ``swingdrive verify`` shows the difference from
    ``exact`` growing as size^2, i.e. relative to the TE as the size). The check compares that, per
    tooth, where the approximation is made, rather than the combined curve (the elastic ``loaded``
    equilibrium can hide a kinematic error in preload). Every tooth is solved with ``exact`` on
    every third WG angle (about 0.1 s); ``warn`` when the difference exceeds
    :data:`FIRST_ORDER_WARN` of the exact peak-to-peak of a tooth, or exact finds no contact
    where the first-order model does.
    """
    from swingdrive.te.api import per_tooth_te, ring_revolution

    if o["model"] == "exact":
        return None
    size = largest_error_mm(errors)
    if not size > 0:
        return None
    phi = ring_revolution(design, o["step_deg"])
    phi = phi[:: max(1, int(math.ceil(phi.size / MAX_CHECK_POINTS)))]
    teeth = np.arange(design.movable_teeth) if o["combine"] != "single" else np.array([o["tooth"]])
    fo, fo_ok, _ = per_tooth_te(design, errors, phi, teeth, o["model"])
    ex, ex_ok, _ = per_tooth_te(design, errors, phi, teeth, "exact")
    both = fo_ok & ex_ok
    lost = float(np.mean(fo_ok & ~ex_ok)) if fo_ok.any() else 0.0
    if not both.any():
        return {"size_mm": size, "warn": True, "message": f"largest error {size:.3g} mm: the exact model finds no valid contact "
                                                          "for these errors; the first-order result is outside its range"}
    diff = float(np.abs(fo - ex)[both].max()) * ARCSEC_PER_RAD
    p2p = float(max(np.ptp(ex[:, k][both[:, k]]) for k in range(ex.shape[1]) if both[:, k].any())) * ARCSEC_PER_RAD
    rel = diff / p2p if p2p > 0 else math.inf
    warn = rel > FIRST_ORDER_WARN or lost > 0.01
    msg = (f"largest error {size:.3g} mm: per tooth, {o['model']} and exact differ by up to {diff:.3g} arcsec, "
           f"{100 * rel:.3g} % of the exact peak-to-peak {p2p:.3g} arcsec"
           + (f"; exact finds no contact at {100 * lost:.3g} % of the points" if lost > 0.01 else "")
           + (" - beyond the first-order model's range; use the exact model" if warn else ""))
    return {"size_mm": size, "max_difference_arcsec": diff, "exact_peak_to_peak_arcsec": p2p, "relative": rel,
            "no_contact_fraction": lost, "warn": bool(warn), "message": msg}


_DESIGN_CACHE: dict = {}
_DESIGN_CACHE_SIZE = 16


def summary_and_checks(design):
    """``design_summary`` and the design checks, kept for the last few designs: they depend on the
    design only, and most edits change an error (about 0.15 s saved per update)."""
    from swingdrive.kinematics import design_summary

    hit = _DESIGN_CACHE.get(design)
    if hit is None:
        summary = design_summary(design)
        hit = (summary, *design_checks(design, summary))
        if len(_DESIGN_CACHE) >= _DESIGN_CACHE_SIZE:
            _DESIGN_CACHE.pop(next(iter(_DESIGN_CACHE)), None)
        _DESIGN_CACHE[design] = hit
    return hit


@router.post("/api/view")
def view(request: Request, body: Any = Body(None)):
    """Summary, checks and TE of the form in one request (the page's update after an edit)."""
    cfg = request.app.state.ctx.config_of(body)  # with this app's uploaded tables
    opts = options_of(body)
    o = te_options(opts)
    groups = choice("groups", opts.get("groups", "all"), ("all", "combined"))
    summary, checks, source = summary_and_checks(cfg.design)
    errors = errors_of(cfg)
    return ok({"summary": summary, "checks": checks, "checks_source": source, "te": te_view(cfg.design, errors, o, groups)})


@router.post("/api/first-order")
def first_order(request: Request, body: Any = Body(None)):
    """The range check of the first-order model for the form's errors (null for ``exact`` or no error)."""
    cfg = request.app.state.ctx.config_of(body)  # with this app's uploaded tables
    o = te_options(options_of(body))
    return ok({"first_order": first_order_check(cfg.design, errors_of(cfg), o)})


# --- the paper's figures ---------------------------------------------------------------------------


@router.post("/api/paper")
def paper(request: Request, body: Any = Body(None)):
    """Wei 2020, Fig. 6a-g recomputed on the form's design, in arc-seconds, with the paper's stated values."""
    from swingdrive.te.study import GROUP_LABELS, PAPER_CLAIMS, paper_study

    cfg = request.app.state.ctx.config_of(body)  # with this app's uploaded tables
    st = paper_study(cfg.design, models=("paper", "linear"), step_deg=1.0)
    figs = []
    for g, label in GROUP_LABELS.items():
        curves = []
        for model in ("paper", "linear"):
            res = st.curves.get((g, model))
            if res is None:
                continue
            c = curve(res, f"{model}", f"{model} model")
            c["y"] = below_resolution(c["y"])
            curves.append(c)
        stated = PAPER_CLAIMS.get(f"max_{g}_deg")
        figs.append({"group": g, "title": label, "curves": curves,
                     "stated_max_arcsec": None if stated is None else stated * 3600.0})
    return ok({"figures": figs, "claims": PAPER_CLAIMS, "combine": "single"})


# --- features and the loaded drive -----------------------------------------------------------------


@router.get("/api/features")
def features():
    """Optional parts of the library the page can show (the loaded drive, the design rules)."""
    return {"load": True, "checks": True}  # every part of the library is installed (a broken import fails)


@router.post("/api/load")
def loaded_drive(request: Request, body: Any = Body(None)):
    """The loaded drive's datasheet (:func:`swingdrive.load.datasheet`): torque-angle curve, load sharing
    (force per tooth over a ring revolution), contact pressure over the cycle against the allowable."""
    from swingdrive import load as mod

    cfg = request.app.state.ctx.config_of(body)  # with this app's uploaded tables
    o = te_options(options_of(body))
    spec, _ = load_spec_of(body)
    errors = errors_of(cfg)
    note = ""
    try:
        ds = mod.datasheet(cfg.design, spec, errors, model=o["model"])
    except ConfigError as exc:
        if spec.rated_torque is not None or "no torque capacity" not in str(exc):
            raise
        # the errors' preload alone exceeds the allowable pressure (capacity 0): state the datasheet at the
        # working torque, as the report does, and say so on the page
        import dataclasses

        ds = mod.datasheet(cfg.design, dataclasses.replace(spec, rated_torque=spec.torque), errors, model=o["model"])
        note = (f"The drive has no torque capacity: the preload of its errors alone exceeds the allowable pressure "
                f"({spec.allowable_pressure:g} MPa). The datasheet takes the working torque {spec.torque:g} N·m as the "
                f"rated torque; give a rated torque to choose another.")
    out = ds.to_dict(arrays=True)
    if note:
        out["warnings"] = [note] + list(out.get("warnings") or [])
    ring = np.degrees(ds.te_wg_angle / cfg.design.signed_ratio)
    step = max(1, int(math.ceil(ring.size / 1500)))  # ~1500 points per curve: smooth, light
    sl = slice(None, None, step)
    out["cycle"] = {
        "ring_angle_deg": np.round(ring[sl], 4), "wg_angle_deg": np.round(np.degrees(ds.te_wg_angle[sl]), 4),
        "force_ring_N": np.round(ds.force_ring_N[sl], 3), "pressure_ring_MPa": np.round(ds.pressure_ring_MPa[sl], 2),
        "pressure_wg_MPa": np.round(ds.pressure_wg_MPa[sl], 2), "loaded_te_arcsec": np.round(ds.loaded_te_arcsec[sl], 5),
        "teeth_loaded": ds.teeth_loaded[sl],
    }
    out.pop("load_sharing", None)
    out.pop("loaded_te_arcsec", None)
    out["teeth"] = int(ds.force_ring_N.shape[1])
    return ok(out)
