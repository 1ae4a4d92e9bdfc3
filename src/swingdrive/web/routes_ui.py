"""The page's own endpoints: one-request views, TOML config files, the full tolerance study, paper figures.

Added to :func:`swingdrive.web.app.create_app` as a router (``include_router``); they reuse its
request parsing (:func:`~swingdrive.web.app.config_of`, the options checks) and return the
library's results as JSON, like the original endpoints, which stay as they are.

What the page needs beyond the basic endpoints, and why it is here:

* ``/vendor/plotly.min.js``: Plotly.js from the installed ``plotly`` wheel (its package data), so
  the charts work offline; no CDN.
* ``POST /api/view``: design summary, design checks and TE curves in one request (the page's
  update after an edit). The TE table adds the mean offset and the rms to the peak-to-peak, the
  combined curve's order spectrum (orders per ring revolution, :func:`te_metrics` of the tolerance
  module), and the linear model's range check (see :func:`first_order_check`). Option ``groups``
  (``"combined"`` or ``"all"``) lets the page draw the combined curve of a slow ``exact`` model first.
* Values below :data:`RESOLUTION_ARCSEC` are round-off, not results: they are sent as 0 and the
  response states the resolution once.
* ``POST /api/config.toml`` / ``POST /api/config/load``: the whole form as a TOML config through
  :mod:`swingdrive.config` (the same parsing and validation as ``swingdrive ... --config``).
* ``POST /api/study/full`` (a :class:`~swingdrive.web.app.StudyJob` with a budget, the yield and
  its interval, percentile intervals), ``/api/study/{id}/sensitivity``, ``/api/study/{id}/allocate``,
  ``/api/study/{id}/report`` (the report of the study on screen: no rerun).
* ``POST /api/rig/mapped``: a rig upload with the page's column mapping; messages name the page's
  controls, not the CLI's options.
* ``POST /api/paper``: the paper's figures (Wei 2020, Fig. 6a-g) in arc-seconds with the values the
  paper states.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import uuid
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from fastapi import APIRouter, Body, File, Form, Request, UploadFile
from fastapi.responses import FileResponse, Response

from swingdrive import resolution as _res
from swingdrive.cli.common import to_jsonable
from swingdrive.config import loads_config, validate_config
from swingdrive.config.core import tomllib
from swingdrive.constants import ARCSEC_PER_RAD  # noqa: E402
from swingdrive.exceptions import ConfigError, SwingdriveError
from swingdrive.report import data as D

# The model's resolution (swingdrive.resolution, shared with the CLI and the report): TE below
# 1e-6 arcsec is round-off (the exact solver converges angles to 2e-8 arcsec, cancelling
# first-order terms leave ~1e-13 arcsec), and so is a Sobol index below 1e-6.
RESOLUTION_ARCSEC = _res.TE_RESOLUTION_ARCSEC
INDEX_RESOLUTION = _res.INDEX_RESOLUTION
SPECTRUM_MAX_ORDERS = 1200  # orders per ring revolution sent (the loaded paper drive's TE sits at 60, 120, ... 600)
# The first-order model's range check (POST /api/first-order, asked by the page after the chart is
# drawn): the combined TE is solved with `exact` too and the largest difference reported, the check
# `swingdrive verify` makes, on the user's own errors, tooth by tooth. The difference grows as the
# square of the error (MODEL.md sect. 6), i.e. relative to the TE as the error.
FIRST_ORDER_WARN = 0.25  # warn (and offer exact) above 25 % of the exact peak-to-peak; state the figure below
MAX_CHECK_POINTS = 720  # WG angles of the exact comparison (every 3 deg of a 2160-point ring revolution)

router = APIRouter()


def _app():
    from swingdrive.web import app as A

    return A


def _fast(obj):
    """:func:`to_jsonable` with a fast path for float arrays (the curves: ~15 000 values a response).

    ``to_jsonable`` walks every element in Python (it was 60 % of the TE view's time); a float array
    becomes a list in C (``tolist``) and only its non-finite values are replaced by ``None``.
    """
    if isinstance(obj, dict):
        return {k: _fast(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_fast(v) for v in obj]
    if isinstance(obj, np.ndarray) and obj.dtype.kind == "f":
        bad = ~np.isfinite(obj)
        if not bad.any():
            return obj.tolist()
        return np.where(bad, None, obj).tolist()  # object array: None where not finite
    return to_jsonable(obj)


def ok(obj) -> Response:
    return Response(json.dumps(_fast(obj), allow_nan=False, separators=(",", ":")), media_type="application/json")


def below_resolution(x, floor=RESOLUTION_ARCSEC):
    """Values with ``|x| < floor`` as exact zeros (NaN kept)."""
    a = np.asarray(x, dtype=float)
    return np.where(np.abs(a) < floor, 0.0, a)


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


def _label(name: str) -> str:
    from swingdrive.te.study import GROUP_LABELS

    return GROUP_LABELS.get(name, name).split(" (")[0]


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
    a = _app()
    for name, res in results.items():
        c = a._curve(res, name, _label(name))
        small = res.valid.any() and res.max_abs() * ARCSEC_PER_RAD < RESOLUTION_ARCSEC
        c["y"] = below_resolution(c["y"]) if not small else np.where(np.isnan(c["y"]), np.nan, 0.0)
        c["below_resolution"] = bool(small)
        curves.append(c)
        if res.valid.any():
            m = te_metrics(res.te, res.valid, res.ring_angle, ())
            row = {k: float(below_resolution(m[k] * ARCSEC_PER_RAD)) for k in ("mean", "peak_to_peak", "max_abs", "rms")}
        else:
            row = dict.fromkeys(("mean", "peak_to_peak", "max_abs", "rms"))
        table.append({"name": name, "label": _label(name), **{f"{k}_arcsec": v for k, v in row.items()},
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
    from swingdrive.te.study import _largest_parameter

    return _largest_parameter(errors)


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
def view(body: Any = Body(None)):
    """Summary, checks and TE of the form in one request (the page's update after an edit)."""
    a = _app()
    cfg = a.config_of(body)
    opts = a.options_of(body)
    o = a._te_options(opts)
    groups = a._choice("groups", opts.get("groups", "all"), ("all", "combined"))
    summary, checks, source = summary_and_checks(cfg.design)
    errors = a._errors_of(cfg)
    return ok({"summary": summary, "checks": checks, "checks_source": source, "te": te_view(cfg.design, errors, o, groups)})


@router.post("/api/first-order")
def first_order(body: Any = Body(None)):
    """The range check of the first-order model for the form's errors (null for ``exact`` or no error)."""
    a = _app()
    cfg = a.config_of(body)
    o = a._te_options(a.options_of(body))
    return ok({"first_order": first_order_check(cfg.design, a._errors_of(cfg), o)})


# --- TOML config files -----------------------------------------------------------------------------

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE_KEY.match(k) else json.dumps(k)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise ConfigError(f"config: cannot write a {type(v).__name__} to TOML")


def dumps_toml(data: dict) -> str:
    """A config ``{section: table}`` as TOML text; sub-tables become ``[section.key]`` tables."""
    lines = ["# swingdrive configuration (lengths mm, angles deg), written by the web app", ""]

    def table(path, t):
        scalars = {k: v for k, v in t.items() if not isinstance(v, dict)}
        subs = {k: v for k, v in t.items() if isinstance(v, dict)}
        if scalars or not subs:
            lines.append(f"[{'.'.join(_key(p) for p in path)}]")
            lines.extend(f"{_key(k)} = {_value(v)}" for k, v in scalars.items())
            lines.append("")
        for k, v in subs.items():
            table(path + [k], v)

    for section, t in data.items():
        if t:
            table([section], t)
    return "\n".join(lines)


def config_tables(body) -> dict:
    """The validated tables of a request body: what a TOML file of the form holds."""
    a = _app()
    cfg = a.config_of(body)
    validate_config(cfg)
    out = {"design": cfg.design.to_dict()}
    for name in ("errors", "tolerances"):
        t = getattr(cfg, name)
        if t:
            out[name] = t
    if isinstance(body, dict) and body.get("load"):
        _, table = load_spec_of(body)  # validated by the loaded drive's own parser
        if table:
            out["load"] = table
    return out


@router.post("/api/config.toml")
def config_toml(body: Any = Body(None)):
    """The form as a TOML config file (validated first: a file the page writes always loads)."""
    text = dumps_toml(to_jsonable(config_tables(body)))
    loads_config(text)  # the round trip must parse
    return Response(text, media_type="application/toml",
                    headers={"Content-Disposition": 'attachment; filename="swingdrive.toml"'})


@router.post("/api/config/load")
async def config_load(file: UploadFile = File(...)):
    """A TOML config file -> its validated tables ``{design, errors, tolerances, rig}`` for the form."""
    name = Path(file.filename or "config.toml").name
    raw = await file.read()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"config file {name!r}: not a TOML text file (not UTF-8)") from None
    try:
        cfg = loads_config(text)
    except ConfigError as exc:
        raise ConfigError(f"config file {name!r}: {exc}") from None
    validate_config(cfg)
    raw = tomllib.loads(text)  # parsed above already: the [load] table as written, for the form
    return ok({"name": name, "design": cfg.design.to_dict(), "errors": cfg.errors, "tolerances": cfg.tolerances, "rig": cfg.rig,
               "load": raw.get("load", {})})


# --- the full tolerance study ----------------------------------------------------------------------


def _study_combine(value):
    if value not in ("loaded", "rigid"):
        raise ConfigError(f"options.study_combine={value!r}: a study simulates whole drives; choose loaded "
                          "(all driving teeth) or rigid (most advanced tooth), not a single tooth")
    return value


def _study_options(body) -> dict:
    a = _app()
    opts = a.options_of(body)
    model = a._choice("model", opts.get("model", "linear"), ("paper", "linear", "exact"))
    o = {
        "model": model,
        "combine": _study_combine(opts.get("study_combine", "loaded")),
        "samples": a._int_option(opts, "samples", 2000, 1, a.MAX_EXACT_SAMPLES if model == "exact" else a.MAX_STUDY_SAMPLES),
        "seed": a._int_option(opts, "seed", 0, 0, 2**63 - 1),
        "confidence": a._float_option(opts, "confidence", 95.0, 50.0, 99.9, "%") / 100.0,
    }
    spec = opts.get("spec", "")
    o["spec_arcsec"] = None if spec in ("", None) else a._float_option(opts, "spec", 0.0, 1e-9, 1e7, "arcsec")
    return o


def full_study_json(res, opts) -> dict:
    """Statistics of a :class:`ToleranceResult` for the page: table with percentile intervals, yield."""
    a = _app()
    conf = opts["confidence"]
    spec_rad = opts["spec_arcsec"] / ARCSEC_PER_RAD if opts["spec_arcsec"] else None
    summ = res.summary(spec_rad=spec_rad, confidence=conf)
    rows = []
    for name in ("peak_to_peak", "max_abs", "rms", "mean"):
        s = summ[f"{name}_deg"]
        row = {"metric": name}
        for k in ("mean", "std", "p50", "p95", "p99"):
            row[k] = float(below_resolution(s[k] * 3600.0))
            ci = s.get(f"{k}_ci")
            if ci is not None:
                row[f"{k}_ci"] = [float(below_resolution(v * 3600.0)) for v in ci]
        rows.append(row)
    counts, edges = res.histogram("peak_to_peak", bins=a.HISTOGRAM_BINS)
    out = {
        "samples": res.samples, "seed": res.seed, "model": res.model, "combine": res.combine, "confidence": conf,
        "table": rows, "histogram": {"counts": counts, "edges": np.asarray(edges) * ARCSEC_PER_RAD},
        "jam_fraction": summ.get("jam_fraction"),
        "p95_arcsec": summ["peak_to_peak_deg"]["p95"] * 3600.0, "p99_arcsec": summ["peak_to_peak_deg"]["p99"] * 3600.0,
        "spec_arcsec": opts["spec_arcsec"], "yield": summ.get("yield"), "yield_ci": summ.get("yield_ci"),
        "resolution_arcsec": RESOLUTION_ARCSEC,
    }
    return out


class FullStudyJob:
    """Factory of a :class:`~swingdrive.web.app.StudyJob` that keeps the result object and counts the yield."""

    @staticmethod
    def make(cfg, opts):
        a = _app()

        class Job(a.StudyJob):
            raw = None

            def _compute(self):  # run, states, cancel and errors: StudyJob._run
                from swingdrive.analysis import tolerance as tol

                spec = self.cfg.tolerance_spec()
                o = self.opts
                res = tol.monte_carlo(self.cfg.design, spec, samples=o["samples"], seed=o["seed"], model=o["model"],
                                      combine=o["combine"], callback=self._tick,
                                      spec_rad=o["spec_arcsec"] / ARCSEC_PER_RAD if o["spec_arcsec"] else None)
                self.raw = res
                return full_study_json(res, o)

        return Job(cfg, opts)


@router.post("/api/study/full")
def study_full(request: Request, body: Any = Body(None)):
    """Start a study with the page's budget and confidence: progress, then yield and intervals."""
    a = _app()
    cfg = a.config_of(body)
    o = _study_options(body)

    cfg.tolerance_spec()  # validate now: the error goes next to its field
    jobs = request.app.state.jobs
    for old in [j for j in jobs.values() if j.state != "running"][:-20]:
        jobs.pop(old.id, None)
    job = FullStudyJob.make(cfg, o).start()
    jobs[job.id] = job
    return ok(job.status())


def _done_job(request, job_id):
    jobs = request.app.state.jobs
    job = jobs.get(job_id)
    if job is None or getattr(job, "raw", None) is None:
        raise ConfigError(f"study={job_id!r}: no finished study on the page (run the study first)")
    return job


@router.post("/api/sensitivity")
def sensitivity(body: Any = Body(None)):
    """Sobol indices of the peak-to-peak TE over the toleranced groups (the form's tolerances)."""
    a = _app()
    from swingdrive.analysis import sensitivity as sens

    cfg = a.config_of(body)
    o = _study_options(body)
    model = "linear" if o["model"] == "exact" else o["model"]
    from swingdrive.config import tolerances_from_table

    spec = tolerances_from_table(cfg.tolerances, cfg.design)
    if len(spec.groups) < 2:
        raise ConfigError(f"tolerances: Sobol indices need at least two toleranced error groups; the form has "
                          f"{', '.join(spec.groups) or 'none'}")
    res = sens.sobol_indices(cfg.design, spec, samples=1024, seed=o["seed"], model=model, combine=o["combine"],
                             confidence=o["confidence"])
    d = res.to_dict()
    for row in d["indices"]:
        row["label"] = _label(row["group"])
        for k in ("S1", "ST", "S1_conf", "ST_conf"):
            row[k] = float(below_resolution(row[k], INDEX_RESOLUTION))
    d["resolution"] = INDEX_RESOLUTION
    d["note"] = ("first-order model" + (" (exact is too slow for Sobol sampling: linear used)" if o["model"] == "exact" else ""))
    return ok(d)


@router.post("/api/allocate")
def allocate(body: Any = Body(None)):
    """Cheapest tolerances meeting the page's budget at the page's yield target."""
    a = _app()
    from swingdrive.analysis import allocation as al

    cfg = a.config_of(body)
    o = _study_options(body)
    if not o["spec_arcsec"]:
        raise ConfigError("spec: give the peak-to-peak TE budget [arcsec] to allocate tolerances against")
    target = a._float_option({"options.yield_target": a.options_of(body).get("yield_target", 99.0)}, "options.yield_target",
                                 99.0, 50.0, 99.99, "%") / 100.0
    model = "linear" if o["model"] == "exact" else o["model"]
    from swingdrive.config import tolerances_from_table

    spec = tolerances_from_table(cfg.tolerances, cfg.design)
    res = al.allocate(cfg.design, spec, spec_rad=o["spec_arcsec"] / ARCSEC_PER_RAD, yield_target=target, seed=o["seed"],
                      model=model, combine=o["combine"])
    d = res.to_dict()
    d["rows"] = [{"group": g, "label": _label(g), "initial_mm": res.initial_tolerances[g], "allocated_mm": t,
                  "cost_factor": res.costs.get(g)} for g, t in res.tolerances.items()]
    return ok(d)


@router.post("/api/study/{job_id}/report")
def study_report(job_id: str, request: Request, body: Any = Body(None)):
    """The HTML report with the study shown on the page (its result object: no rerun)."""
    from swingdrive.report import ReportOptions, build_report

    a = _app()
    job = _done_job(request, job_id)
    cfg = a.config_of(body)
    o = a._te_options(a.options_of(body))
    rig_id = (body.get("rig_id") or None) if isinstance(body, dict) else None
    recordings = request.app.state.recordings
    if rig_id is not None and rig_id not in recordings:
        raise ConfigError(f"rig_id={rig_id!r}: no such uploaded recording (upload it again)")
    work = request.app.state.workdir
    out = work / f"report-{uuid.uuid4().hex[:8]}.html"
    ro = ReportOptions(samples=job.raw.samples, seed=job.raw.seed, paper_errors_if_empty=False, study=job.raw, **o)
    build_report(cfg, out, recording=recordings.get(rig_id) if rig_id else None, options=ro)
    data = out.read_bytes()
    out.unlink(missing_ok=True)
    return Response(data, media_type="text/html", headers={"Content-Disposition": 'attachment; filename="swingdrive_report.html"'})


# --- rig upload with the page's column mapping -----------------------------------------------------

# CLI option -> the page's control of the same meaning (messages of swingdrive.rig.io name the CLI's)
PAGE_CONTROLS = {
    "--input-col NAME": "the 'input column' box (Rig recording)",
    "--output-col NAME": "the 'output column' box (Rig recording)",
    "--time-col NAME": "the 'time column' box (Rig recording)",
    "--input-lines": "'input encoder lines' (Rig recording)",
    "--output-lines": "'output encoder lines' (Rig recording)",
    "--counts-per-line": "'counts per line'",
    "--format parquet": "give it a .parquet name",
    "--input-col": "the 'input column' box",
    "--output-col": "the 'output column' box",
    "--time-col": "the 'time column' box",
}


def page_message(msg: str) -> str:
    for cli, page in PAGE_CONTROLS.items():
        msg = msg.replace(cli, page)
    return msg


@router.post("/api/rig/mapped")
def rig_mapped(request: Request, file: UploadFile = File(...), config: str = Form("{}"), mapping: str = Form("{}")):
    """:func:`swingdrive.rig.analysis.analyze_file` with the page's column mapping, then the comparison."""
    a = _app()
    from swingdrive.rig import analysis as rig
    from swingdrive.rig.io import Encoder, ReadOptions

    try:
        body = json.loads(config or "{}")
        m = a.coerce(json.loads(mapping or "{}"))
    except ValueError:
        raise ConfigError("config: the form field must be JSON") from None
    if not isinstance(m, dict):
        raise ConfigError("mapping: must be a JSON object")
    cfg = a.config_of(body)
    o = a._te_options(a.options_of(body))

    def col(key, default):
        v = m.get(key)
        return default if v in (None, "") else str(v)

    def lines(key):
        v = m.get(key)
        if v in (None, ""):
            return None
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ConfigError(f"rig.{key}={v!r}: encoder lines per revolution must be a positive integer")
        return v

    cpl = m.get("counts_per_line") or 4
    if isinstance(cpl, bool) or not isinstance(cpl, int) or cpl < 1:
        raise ConfigError(f"rig.counts_per_line={cpl!r}: must be a positive integer (4 for plain quadrature)")
    try:
        ropts = ReadOptions(time_col=col("time_col", "time_s"), input_col=col("input_col", None), output_col=col("output_col", None),
                            input_encoder=Encoder(lines("input_lines"), cpl), output_encoder=Encoder(lines("output_lines"), cpl))
    except SwingdriveError as exc:
        return a.user_error(page_message(str(exc)), field="rig.mapping")
    name = Path(file.filename or "recording.csv").name
    low = name.lower()
    if not low.endswith((".csv", ".csv.gz", ".parquet", ".pq", ".gz")):
        return a.user_error(f"file={name!r}: a recording is a .csv, .csv.gz or .parquet file", field="rig.file")
    rid = uuid.uuid4().hex[:12]
    folder = request.app.state.workdir / f"rig-{rid}"
    folder.mkdir()
    path = folder / re.sub(r"[^\w.\-]", "_", name)
    with path.open("wb") as fh:
        shutil.copyfileobj(file.file, fh)
    try:
        an = rig.analyze_file(path, cfg.design, ropts)
    except SwingdriveError as exc:
        shutil.rmtree(folder, ignore_errors=True)
        msg = page_message(str(exc).replace(str(path), name))
        field = "rig.mapping" if "column" in msg else "rig.file"
        return a.user_error(msg, field=field)
    request.app.state.recordings[rid] = path
    summary = an.to_dict()
    summary["source"] = name
    out = {"id": rid, "summary": summary, "curves": [], "comparison": None, "message": ""}
    from swingdrive.rig import compare as cmp

    step = lambda n: max(1, int(math.ceil(n / a.MAX_CURVE_POINTS)))  # noqa: E731
    combine = "loaded" if o["combine"] == "single" else o["combine"]
    c = cmp.compare_with_model(an, cfg.design, a._errors_of(cfg), model=o["model"], combine=combine)
    k = step(c.angle_deg.size)
    out["comparison"] = c.to_dict()
    out["curves"] = [
        {"name": "rig", "label": "rig, synchronous average (zero mean)", "x": c.angle_deg[::k], "y": c.measured_deg[::k] * 3600.0},
        {"name": "model", "label": f"model {c.model}, {c.combine} (zero mean, shifted {c.shift_deg:+.3g} deg)",
         "x": c.angle_deg[::k], "y": c.model_deg[::k] * 3600.0},
    ]
    if o["combine"] == "single":
        out["message"] = "the rig measures the whole drive: the model is compared as 'loaded' (all driving teeth), not 'single'"
    return ok(out)


# --- the paper's figures ---------------------------------------------------------------------------


@router.post("/api/paper")
def paper(body: Any = Body(None)):
    """Wei 2020, Fig. 6a-g recomputed on the form's design, in arc-seconds, with the paper's stated values."""
    from swingdrive.te.study import GROUP_LABELS, PAPER_CLAIMS, paper_study

    a = _app()
    cfg = a.config_of(body)
    st = paper_study(cfg.design, models=("paper", "linear"), step_deg=1.0)
    figs = []
    for g, label in GROUP_LABELS.items():
        curves = []
        for model in ("paper", "linear"):
            res = st.curves.get((g, model))
            if res is None:
                continue
            c = a._curve(res, f"{model}", f"{model} model")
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


def load_spec_of(body):
    """The ``[load]`` table of a request (form text coerced), parsed by :mod:`swingdrive.load`."""
    from swingdrive.config import load_spec_from_table

    a = _app()
    t = body.get("load") if isinstance(body, dict) else None
    t = a.coerce({k: v for k, v in (t or {}).items() if v not in ("", None)}) if isinstance(t, dict) else t
    return load_spec_from_table(t or {}), (t or {})


@router.post("/api/load")
def loaded_drive(body: Any = Body(None)):
    """The loaded drive's datasheet (:func:`swingdrive.load.datasheet`): torque-angle curve, load sharing
    (force per tooth over a ring revolution), contact pressure over the cycle against the allowable."""
    from swingdrive import load as mod

    a = _app()
    cfg = a.config_of(body)
    o = a._te_options(a.options_of(body))
    spec, _ = load_spec_of(body)
    errors = a._errors_of(cfg)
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
