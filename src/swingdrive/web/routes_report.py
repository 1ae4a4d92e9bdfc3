"""The report endpoints: the HTML report of the form's drive, and of the study shown on the page.

* ``POST /api/report``: :func:`swingdrive.report.build_report` of the form (its own Monte Carlo
  of ``options.samples`` assemblies), with an uploaded rig recording when ``rig_id`` names one;
* ``POST /api/study/{id}/report``: the same with the page's finished full study as it is (its
  result object: no rerun).

The report is written into the app's work folder, read back and removed (:func:`make_router`).
"""

from __future__ import annotations

import uuid
from typing import Any

from fastapi import APIRouter, Body

from swingdrive.exceptions import ConfigError, shown
from swingdrive.web.common import (
    MAX_STUDY_SAMPLES,
    WebContext,
    attachment,
    int_option,
    options_of,
    rig_id_of,
    te_options,
)

REPORT_NAME = "swingdrive_report.html"


def _uploaded(ctx: WebContext, body):
    """The request's ``rig_id`` if it names a recording uploaded to this app, ``None`` if absent; else a 422."""
    rig_id = rig_id_of(body)
    if rig_id is not None and (not isinstance(rig_id, str) or rig_id not in ctx.recordings):
        raise ConfigError(f"rig_id={shown(rig_id)}: no such uploaded recording (upload it again)")
    return rig_id


def _report_bytes(ctx: WebContext, cfg, rig_id, options) -> bytes:
    """The HTML report of ``cfg`` built in the work folder, read back and removed."""
    from swingdrive.report import build_report

    out = ctx.work / f"report-{uuid.uuid4().hex[:8]}.html"
    build_report(cfg, out, recording=ctx.recording(rig_id), options=options)
    data = out.read_bytes()
    out.unlink(missing_ok=True)
    return data


def make_router(ctx: WebContext) -> APIRouter:
    """The report endpoints of the app whose state (recordings, jobs, work folder) is ``ctx``."""
    router = APIRouter()

    @router.post("/api/report")
    def report(body: Any = Body(None)):
        from swingdrive.report import ReportOptions

        cfg = ctx.config_of(body)
        o = te_options(options_of(body))
        rig_id = _uploaded(ctx, body)
        samples = int_option(options_of(body), "samples", 5000, 1, MAX_STUDY_SAMPLES)
        data = _report_bytes(ctx, cfg, rig_id, ReportOptions(samples=samples, paper_errors_if_empty=False, **o))
        return attachment(data, "text/html", REPORT_NAME)

    @router.post("/api/study/{job_id}/report")
    def study_report(job_id: str, body: Any = Body(None)):
        """The HTML report with the study shown on the page (its result object: no rerun)."""
        from swingdrive.report import ReportOptions

        job = ctx.jobs.get(job_id)
        if job is None or getattr(job, "raw", None) is None:
            raise ConfigError(f"study={job_id!r}: no finished study on the page (run the study first)")
        cfg = ctx.config_of(body)
        o = te_options(options_of(body))
        rig_id = _uploaded(ctx, body)
        ro = ReportOptions(samples=job.raw.samples, seed=job.raw.seed, paper_errors_if_empty=False, study=job.raw, **o)
        return attachment(_report_bytes(ctx, cfg, rig_id, ro), "text/html", REPORT_NAME)

    return router
