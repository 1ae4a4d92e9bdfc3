"""The local web app: edit a drive, watch it turn, see its TE, run a tolerance study, compare a rig run.

A FastAPI application with JSON endpoints and one static page (``static/index.html`` + ``app.js``,
plain JavaScript that draws the drive and the curves from the JSON the server returns). The
server only parses requests, calls the library and serialises its results; it holds no model code.

Requests carry the same tables as a TOML config (``design``, ``errors``, ``tolerances``), with
numbers possibly typed as text (form fields): a text that reads as a number is taken as one, any
other text is passed on so that the library's own validation names the field and the rule. A user
mistake (:class:`~swingdrive.exceptions.SwingdriveError`) comes back as HTTP 422 with
``{"field": ..., "message": ...}``; ``field`` is the form field the message names (e.g.
``design.roller_radius``, ``errors.wg_eccentricity.magnitude``) so the page can show it next to
that field. Anything else is a 500 with a one-line message; the server keeps serving either way.

This module only assembles the application: its state (:class:`~swingdrive.web.common.WebContext`:
a work folder for uploads and generated files, removed at shutdown when the app made it, the
uploads and the study jobs), its exception handlers, the page and its static files, and the
routers, by area:

========================================  =================================================================
:mod:`~swingdrive.web.routes_ui`          the page's views: design checks and TE, first-order check, paper, loaded drive
:mod:`~swingdrive.web.routes_config`      the form as a TOML config file, and back
:mod:`~swingdrive.web.routes_drive`       version, defaults, design summary, TE curves, drawing, profile files
:mod:`~swingdrive.web.routes_study`       tolerance studies (background jobs), sensitivity, allocation
:mod:`~swingdrive.web.routes_report`      the HTML report, of the form or of the study on the page
:mod:`~swingdrive.web.routes_rig`         uploads: WG profile tables, rig recordings and their comparison
:mod:`~swingdrive.web.routes_explore`     the design exploration tab: sweep and Pareto search
========================================  =================================================================

Request parsing and the JSON answers shared by the routers are :mod:`swingdrive.web.common`'s,
the request checks :mod:`swingdrive.web.validate`'s, the study jobs :mod:`swingdrive.web.study`'s.
"""

from __future__ import annotations

import shutil
import tempfile
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from swingdrive import __version__
from swingdrive.exceptions import SwingdriveError, cut_message
from swingdrive.web import (
    routes_config,
    routes_drive,
    routes_explore,
    routes_report,
    routes_rig,
    routes_study,
    routes_ui,
)
from swingdrive.web.common import STATIC, WebContext, user_error
from swingdrive.web.validate import install, scrub


def _install_handlers(app: FastAPI, ctx: WebContext) -> None:
    """Every failure answers ``{"field", "message"}``: a user mistake 422, a bad request 4xx, a bug 500."""
    install(app, user_error)  # unknown routes, broken bodies, body size limits

    @app.exception_handler(SwingdriveError)
    async def _user_mistake(request, exc):  # never a server path in a message: the upload's id or name instead
        names = {str(p): tid for tid, p in ctx.tables.items()} | {str(p): p.name for p in ctx.recordings.values()}
        return user_error(scrub(str(exc), names).replace(str(ctx.work), "<app folder>"))

    @app.exception_handler(RequestValidationError)
    async def _bad_request(request, exc):
        errs = exc.errors() or [{}]
        first = errs[0]
        if first.get("type") == "json_invalid":
            detail = (first.get("ctx") or {}).get("error", "")
            return user_error(f"request: the body is not valid JSON{f' ({detail})' if detail else ''}", field=None)
        where = ".".join(str(p) for p in first.get("loc", ())[1:] if isinstance(p, str))
        return user_error(f"request{f' {where}' if where else ''}: {first.get('msg', 'invalid request')}", field=where or None)

    @app.exception_handler(Exception)
    async def _bug(request, exc):
        return JSONResponse({"field": None, "message": cut_message(f"internal error: {type(exc).__name__}: {exc}")},
                            status_code=500)


def create_app(workdir: str | Path | None = None) -> FastAPI:
    """The web app.

    Parameters
    ----------
    workdir : str or Path, optional
        Folder for uploads and generated files (default: a temporary one, removed at shutdown).

    Returns
    -------
    FastAPI
        The application; its state is ``app.state.ctx`` (a :class:`~swingdrive.web.common.WebContext`
        of its own: several apps in one process share nothing).
    """
    own_dir = workdir is None
    work = Path(tempfile.mkdtemp(prefix="swingdrive-web-")) if own_dir else Path(workdir)
    work.mkdir(parents=True, exist_ok=True)
    ctx = WebContext(work, own_dir)

    @asynccontextmanager
    async def lifespan(app):
        yield
        for job in ctx.jobs.values():
            job.cancel()
        if ctx.own_dir:
            shutil.rmtree(ctx.work, ignore_errors=True)

    app = FastAPI(title="swingdrive", version=__version__, lifespan=lifespan, docs_url=None, redoc_url=None)
    app.state.ctx = ctx
    app.state.jobs = ctx.jobs
    app.state.recordings = ctx.recordings
    app.state.workdir = ctx.work
    app.state.tables = ctx.tables
    _install_handlers(app, ctx)

    @app.get("/", include_in_schema=False)
    def index():
        return FileResponse(STATIC / "index.html", media_type="text/html")

    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    app.include_router(routes_ui.router)
    app.include_router(routes_config.router)
    app.include_router(routes_drive.make_router(ctx))
    app.include_router(routes_study.make_router(ctx))  # /api/study/full before /api/study/{job_id}, as before
    app.include_router(routes_report.make_router(ctx))
    app.include_router(routes_rig.make_router(ctx))
    app.include_router(routes_explore.router)
    return app
