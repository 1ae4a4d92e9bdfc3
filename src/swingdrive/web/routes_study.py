"""The tolerance study endpoints: start, poll and cancel a study; the page's full study, sensitivity, allocation.

* ``POST /api/study/full``: a :class:`~swingdrive.web.study.FullStudyJob` with the page's budget
  and confidence (progress, then the yield and percentile intervals);
* ``POST /api/sensitivity``: Sobol indices of the peak-to-peak TE over the toleranced groups
  (:func:`swingdrive.analysis.sensitivity.sobol_indices`);
* ``POST /api/allocate``: the cheapest tolerances meeting the budget at the yield target
  (:func:`swingdrive.analysis.allocation.allocate`);
* ``POST /api/study``: the basic study (a :class:`~swingdrive.web.study.StudyJob`);
  ``GET /api/study/{id}``: its progress and result; ``POST /api/study/{id}/cancel``.

The jobs of an app live in its :class:`~swingdrive.web.common.WebContext` (:func:`make_router`).
The report of a finished study is in :mod:`swingdrive.web.routes_report`.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Body

from swingdrive.constants import ARCSEC_PER_RAD, DRIVE_COMBINES, MODELS
from swingdrive.exceptions import ConfigError
from swingdrive.web.common import (
    INDEX_RESOLUTION,
    MAX_EXACT_SAMPLES,
    MAX_STUDY_SAMPLES,
    WebContext,
    below_resolution,
    choice,
    float_option,
    group_label,
    int_option,
    ok,
    ok_json,
    options_of,
)
from swingdrive.web.study import FullStudyJob, StudyJob, study_options

SOBOL_BASE_SAMPLES = 1024  # Saltelli base sample of the page's Sobol study (as the report's): indices settle to ~0.02


def make_router(ctx: WebContext) -> APIRouter:
    """The study endpoints of the app whose state (its jobs) is ``ctx``."""
    router = APIRouter()

    @router.post("/api/study/full")
    def study_full(body: Any = Body(None)):
        """Start a study with the page's budget and confidence: progress, then yield and intervals."""
        cfg = ctx.config_of(body)
        o = study_options(body)

        cfg.tolerance_spec()  # validate now: the error goes next to its field
        return ok(ctx.add_job(FullStudyJob(cfg, o).start()).status())

    @router.post("/api/sensitivity")
    def sensitivity(body: Any = Body(None)):
        """Sobol indices of the peak-to-peak TE over the toleranced groups (the form's tolerances)."""
        from swingdrive.analysis import sensitivity as sens

        cfg = ctx.config_of(body)
        o = study_options(body)
        model = "linear" if o["model"] == "exact" else o["model"]

        spec = cfg.tolerance_spec()
        if len(spec.groups) < 2:
            raise ConfigError(f"tolerances: Sobol indices need at least two toleranced error groups; the form has "
                              f"{', '.join(spec.groups) or 'none'}")
        res = sens.sobol_indices(cfg.design, spec, samples=SOBOL_BASE_SAMPLES, seed=o["seed"], model=model,
                                 combine=o["combine"], confidence=o["confidence"])
        d = res.to_dict()
        for row in d["indices"]:
            row["label"] = group_label(row["group"])
            for k in ("S1", "ST", "S1_conf", "ST_conf"):
                row[k] = float(below_resolution(row[k], INDEX_RESOLUTION))
        d["resolution"] = INDEX_RESOLUTION
        d["note"] = ("first-order model" + (" (exact is too slow for Sobol sampling: linear used)" if o["model"] == "exact" else ""))
        return ok(d)

    @router.post("/api/allocate")
    def allocate(body: Any = Body(None)):
        """Cheapest tolerances meeting the page's budget at the page's yield target."""
        from swingdrive.analysis import allocation as al

        cfg = ctx.config_of(body)
        o = study_options(body)
        if not o["spec_arcsec"]:
            raise ConfigError("spec: give the peak-to-peak TE budget [arcsec] to allocate tolerances against")
        target = float_option({"options.yield_target": options_of(body).get("yield_target", 99.0)}, "options.yield_target",
                              99.0, 50.0, 99.99, "%") / 100.0
        model = "linear" if o["model"] == "exact" else o["model"]

        spec = cfg.tolerance_spec()
        res = al.allocate(cfg.design, spec, spec_rad=o["spec_arcsec"] / ARCSEC_PER_RAD, yield_target=target, seed=o["seed"],
                          model=model, combine=o["combine"])
        d = res.to_dict()
        d["rows"] = [{"group": g, "label": group_label(g), "initial_mm": res.initial_tolerances[g], "allocated_mm": t,
                      "cost_factor": res.costs.get(g)} for g, t in res.tolerances.items()]
        return ok(d)

    @router.post("/api/study")
    def study_start(body: Any = Body(None)):
        cfg = ctx.config_of(body)
        opts = options_of(body)
        model = choice("model", opts.get("model", "linear"), MODELS)
        o = {
            "model": model,
            "combine": choice("combine", opts.get("combine", "loaded"), DRIVE_COMBINES),
            "samples": int_option(opts, "samples", 2000, 1, MAX_EXACT_SAMPLES if model == "exact" else MAX_STUDY_SAMPLES),
            "seed": int_option(opts, "seed", 0, 0, 2**63 - 1),
        }

        cfg.tolerance_spec()  # validate now: the error goes next to its field
        return ok_json(ctx.add_job(StudyJob(cfg, o).start()).status())

    @router.get("/api/study/{job_id}")
    def study_status(job_id: str):
        return ok_json(ctx.job(job_id).status())

    @router.post("/api/study/{job_id}/cancel")
    def study_cancel(job_id: str):
        job = ctx.job(job_id)
        job.cancel()
        job.thread.join(timeout=5.0)
        return ok_json(job.status())

    return router
