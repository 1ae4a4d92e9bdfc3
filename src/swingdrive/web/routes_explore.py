"""The page's design exploration: a one- or two-parameter sweep of the form's drive, and a small Pareto search.

One of the routers of :func:`swingdrive.web.app.create_app`; request parsing and the answers are
:mod:`swingdrive.web.common`'s.
Both endpoints take the form's body (``design``, ``errors``, ``tolerances``, ``load``, ``options``)
plus an ``explore`` object with the tab's controls; every error is the app's 422
``{"field", "message"}`` body naming the control (``explore.p1.n``, ``explore.population``, ...).

* ``POST /api/explore/sweep``: :func:`swingdrive.explore.sweep.sweep` around the form's design, with
  the requirement derived from the form as ``swingdrive sweep`` derives it from a config (the form's
  ``[tolerances]``, its rated torque and allowable pressure). A request is bounded by an estimate of
  its cost (:data:`SWEEP_BUDGET_S`, per-point costs measured on the paper drive), so it answers in a
  few seconds; a larger grid is refused with the estimate and the largest grid that fits.
* ``POST /api/explore/optimize``: :func:`swingdrive.explore.search.optimize` on the paper's
  requirement (Wei 2020's drive is its reference), population x generations bounded by
  :data:`MAX_OPT_EVALUATIONS` so that it finishes within ~20 s. It returns the front's designs with
  their full ``[design]`` and ``[load]`` tables: clicking a point on the page loads them into the form.
"""

from __future__ import annotations

import time
from typing import Any

from fastapi import APIRouter, Body, Request

from swingdrive.exceptions import ConfigError, shown
from swingdrive.validation import is_finite_real
from swingdrive.web.common import body_object, coerce, ok, user_error
from swingdrive.web.validate import REQUEST_KEYS

router = APIRouter()
EXTRA_KEYS = REQUEST_KEYS + ("explore",)

# Seconds per grid point, measured on the paper drive (2 cores, one request): the kinematic metrics and the
# loaded-drive figures ~0.01-0.03 s each; te_p99 runs a 2000-assembly Monte Carlo per point, ~0.30 s.
POINT_COST_S = {"te_p99": 0.30, "lost_motion_p99": 0.03, "outer_diameter": 0.03}
POINT_COST_DEFAULT_S = 0.015
SWEEP_BUDGET_S = 6.0  # estimated seconds a sweep request may take
MAX_OPT_EVALUATIONS = 600  # population x generations: 300 evaluations took 3.0 s (paper requirement, default objectives)
MAX_OPT_POPULATION = 40
MAX_OPT_GENERATIONS = 30


def _explore_of(body) -> dict:
    return body_object(body, "explore", "explore: must be an object of the exploration tab's controls")


def _err(field: str, message: str):
    return user_error(f"{field}: {message}" if not message.startswith(field) else message, field=field)


def _int(e, key, default, lo, hi, prefix="explore"):
    v = e.get(key, default)
    if v in ("", None):
        v = default
    if not is_finite_real(v) or not float(v).is_integer() or not lo <= v <= hi:
        raise _Bad(f"{prefix}.{key}", f"{prefix}.{key}={shown(v)}: must be an integer from {lo} to {hi}")
    return int(v)


class _Bad(Exception):
    def __init__(self, field, message):
        super().__init__(message)
        self.field = field


def _load_table(body) -> dict:
    t = body.get("load") if isinstance(body, dict) else None
    if not isinstance(t, dict):
        return {}
    return coerce({k: v for k, v in t.items() if v not in ("", None)})


def _parse_sweep(e):
    from swingdrive.explore.objectives import OBJECTIVES
    from swingdrive.explore.sweep import SWEEP_PARAMETERS, parse_param

    params = []
    for slot in ("p1", "p2"):
        p = e.get(slot)
        if p in (None, "", {}) or (isinstance(p, dict) and p.get("name") in ("", None)):
            if slot == "p1":
                raise _Bad("explore.p1.name", f"explore.p1.name: choose a parameter ({', '.join(SWEEP_PARAMETERS)})")
            continue
        if not isinstance(p, dict):
            raise _Bad(f"explore.{slot}", f"explore.{slot}: must be {{name, lo, hi, n}}")
        name = p.get("name")
        if name not in SWEEP_PARAMETERS:
            raise _Bad(f"explore.{slot}.name", f"explore.{slot}.name={shown(name)}: choose one of {', '.join(SWEEP_PARAMETERS)}")
        for k in ("lo", "hi"):
            v = p.get(k)
            if not is_finite_real(v):
                raise _Bad(f"explore.{slot}.{k}", f"explore.{slot}.{k}={shown(v)}: must be a number")
        if not p["hi"] > p["lo"]:
            raise _Bad(f"explore.{slot}.hi", f"explore.{slot}.hi={p['hi']!r}: must exceed explore.{slot}.lo={p['lo']!r}")
        n = _int(p, "n", 11, 2, 1000, f"explore.{slot}")
        try:
            params.append(parse_param(f"{name}={p['lo']!r}:{p['hi']!r}:{n}", f"explore.{slot}"))
        except ConfigError as exc:
            raise _Bad(f"explore.{slot}.n" if "N" in str(exc) or "tooth" in str(exc) else f"explore.{slot}", str(exc)) from None
    if len(params) == 2 and params[0][0] == params[1][0]:
        raise _Bad("explore.p2.name", f"explore.p2.name={params[1][0]!r}: the same parameter as explore.p1.name")
    metrics = e.get("metrics") or ["outer_diameter", "min_transmission_angle"]
    if isinstance(metrics, str):
        metrics = [m.strip() for m in metrics.split(",") if m.strip()]
    if not isinstance(metrics, list) or not 1 <= len(metrics) <= 4:
        raise _Bad("explore.metrics", f"explore.metrics={shown(metrics)}: choose one to four metrics")
    for m in metrics:
        if m not in OBJECTIVES:
            raise _Bad("explore.metrics", f"explore.metrics: unknown metric {shown(m)}; choose from {', '.join(OBJECTIVES)}")
    return params, list(dict.fromkeys(metrics))


def sweep_cost_s(n_points: int, metrics) -> float:
    """Estimated seconds of a sweep: points x the sum of the metrics' per-point costs."""
    return n_points * sum(POINT_COST_S.get(m, POINT_COST_DEFAULT_S) for m in metrics)


@router.post("/api/explore/sweep")
def explore_sweep(request: Request, body: Any = Body(None)):
    """A one- or two-parameter sweep of the form's design (``swingdrive sweep``), bounded to a few seconds."""
    from swingdrive.explore.objectives import OBJECTIVES
    from swingdrive.explore.requirement import PAPER_FACE_WIDTH_MM, requirement_of_config
    from swingdrive.explore.sweep import sweep

    cfg = request.app.state.ctx.config_of(body, extra=EXTRA_KEYS)  # with this app's uploaded tables
    try:
        e = _explore_of(body)
        params, metrics = _parse_sweep(e)
        n = 1
        for _, v in params:
            n *= len(v)
        cost = sweep_cost_s(n, metrics)
        if cost > SWEEP_BUDGET_S:
            per = cost / n
            fit = int(SWEEP_BUDGET_S / per)
            slot = "explore.p2.n" if len(params) == 2 else "explore.p1.n"
            raise _Bad(slot, f"{slot}: {n} grid points of {', '.join(metrics)} would take ~{cost:.0f} s (about "
                       f"{per * 1000:.0f} ms a point); the page runs at most ~{SWEEP_BUDGET_S:g} s, i.e. {fit} points "
                       f"here; use fewer points, drop te_p99, or run `swingdrive sweep` for a larger grid")
    except _Bad as bad:
        return _err(bad.field, str(bad))
    load_t = _load_table(body)
    req = requirement_of_config(cfg.tolerances, load_t)  # as `swingdrive sweep CONFIG` without --requirement
    base = cfg.design.to_dict()
    base["face_width"] = float(load_t.get("face_width", PAPER_FACE_WIDTH_MM))
    t0 = time.perf_counter()
    res = sweep(base, params, metrics, req)
    out = res.to_dict()
    out["labels"] = {m: OBJECTIVES[m].description for m in metrics}
    out["seconds"] = round(time.perf_counter() - t0, 3)
    return ok(out)


@router.post("/api/explore/optimize")
def explore_optimize(request: Request, body: Any = Body(None)):
    """A small NSGA-II search on the paper's requirement (``swingdrive optimize``), bounded to ~20 s."""
    from swingdrive.explore.objectives import OBJECTIVES, default_objectives, parse_objectives
    from swingdrive.explore.output import design_tables
    from swingdrive.explore.requirement import paper_requirement
    from swingdrive.explore.search import optimize

    request.app.state.ctx.config_of(body, extra=EXTRA_KEYS)  # the form must be valid like for any request (its design is not used)
    try:
        e = _explore_of(body)
        pop = _int(e, "population", 12, 4, MAX_OPT_POPULATION)
        gen = _int(e, "generations", 5, 1, MAX_OPT_GENERATIONS)
        seed = _int(e, "seed", 1, 0, 2**31 - 1)
        if pop * gen > MAX_OPT_EVALUATIONS:
            raise _Bad("explore.generations", f"explore.generations={gen}: population x generations = {pop * gen}, at "
                       f"most {MAX_OPT_EVALUATIONS} on the page (~20 s); run `swingdrive optimize` for a larger search")
        objs = e.get("objectives")
        try:
            objectives = default_objectives() if objs in (None, "", []) else parse_objectives(
                objs if isinstance(objs, str) else ",".join(map(str, objs)), "explore.objectives", minimum=2, maximum=3)
        except ConfigError as exc:
            raise _Bad("explore.objectives", str(exc)) from None
    except _Bad as bad:
        return _err(bad.field, str(bad))
    req = paper_requirement()
    t0 = time.perf_counter()
    res = optimize(req, objectives, generations=gen, population=pop, seed=seed)
    designs = []
    for i, ev in enumerate(res.designs):
        tables = design_tables(ev.params, req)
        designs.append({"index": i + 1, "objectives": dict(ev.objectives), "margins": dict(ev.margins),
                        "design": tables["design"], "load": tables.get("load")})
    return ok({
        "objectives": list(objectives), "senses": dict(res.senses),
        "units": {o: OBJECTIVES[o].unit for o in objectives}, "designs": designs,
        "paper": {"objectives": dict(res.paper.objectives), "feasible": res.paper.feasible},
        "evaluations": res.evaluations, "feasible_evaluations": res.archive_feasible, "front_size": res.front_size,
        "seconds": round(time.perf_counter() - t0, 3), "requirement": "the paper's (Wei 2020 drive as reference)",
    })
