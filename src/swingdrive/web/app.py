"""The local web app: edit a drive, watch it turn, see its TE, run a tolerance study, compare a rig run.

A FastAPI application with JSON endpoints and one static page (``static/index.html`` + ``app.js``,
plain JavaScript that draws the drive and the curves in SVG from the JSON the server returns). The
server only parses requests, calls the library and serialises its results; it holds no model code.

Requests carry the same tables as a TOML config (``design``, ``errors``, ``tolerances``), with
numbers possibly typed as text (form fields): a text that reads as a number is taken as one, any
other text is passed on so that the library's own validation names the field and the rule. A user
mistake (:class:`~swingdrive.exceptions.SwingdriveError`) comes back as HTTP 422 with
``{"field": ..., "message": ...}``; ``field`` is the form field the message names (e.g.
``design.roller_radius``, ``errors.wg_eccentricity.magnitude``) so the page can show it next to
that field. Anything else is a 500 with a one-line message; the server keeps serving either way.

The Monte-Carlo study runs in a background thread; the library's progress callback reports every
chunk, so that the page can poll its progress and cancel it between chunks (:class:`StudyJob`). Uploaded recordings and generated
files live in a temporary folder removed when the app shuts down.
"""

from __future__ import annotations

import math
import re
import shutil
import tempfile
import threading
import time
import uuid
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

import numpy as np
from fastapi import Body, FastAPI, File, Form, UploadFile
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles

from swingdrive import __version__
from swingdrive.analysis.tolerance import Cancelled as StudyCancelled  # the library's stop signal for a progress callback
from swingdrive.config import SECTIONS, parse_config
from swingdrive.constants import ARCSEC_PER_RAD, COMBINES, DRIVE_COMBINES, MODELS
from swingdrive.design import Design
from swingdrive.exceptions import ConfigError, SwingdriveError, cut_message, shown
from swingdrive.io.jsonable import to_jsonable
from swingdrive.report import data as D
from swingdrive.validation import check_choice as _choice
from swingdrive.validation import is_integer, is_real
from swingdrive.web.validate import (
    REQUEST_KEYS,
    check_body,
    install,
    release_freed_memory,
    resolve_tables,
    safe_filename,
    scrub,
    store_table,
)

STATIC = Path(__file__).with_name("static")
DRAWING_FRAMES = 180  # frames of the animation over one WG revolution: 2 deg steps, smooth at 30 fps
MAX_FRAMES = 720
PROFILE_POINTS_PER_CYCLE = 120  # points per WG lobe / ring tooth space in the drawing: smooth on screen
WEB_STEP_DEG = 1.0  # WG step of the TE curves [deg]: 2160 points per ring revolution of the paper drive
MAX_CURVE_POINTS = 4000  # points sent per curve; the page draws them as one SVG polyline
MAX_STUDY_SAMPLES = 2_000_000  # about a minute of the fast Monte Carlo: a study the page can still wait for
MAX_EXACT_SAMPLES = 2_000  # the exact model solves every assembly (~0.2 s each)
HISTOGRAM_BINS = 40


# --- request parsing and errors -------------------------------------------------------------------

_NUMBER = re.compile(r"^[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?$")
_INT = re.compile(r"^[+-]?\d+$")


def coerce(value, depth: int = 0):
    """Form values to TOML-like values: numeric text becomes a number, the rest is left to the library."""
    if depth > 64:  # check_body refuses deeper bodies first; this only bounds the recursion
        raise ConfigError("request: nested too deeply")
    if isinstance(value, dict):
        return {k: coerce(v, depth + 1) for k, v in value.items()}
    if isinstance(value, list):
        return [coerce(v, depth + 1) for v in value]
    if isinstance(value, str):
        text = value.strip()
        if _INT.match(text):
            return int(text)
        if _NUMBER.match(text):
            return float(text)
    return value


_FIELD = re.compile(r"^(\[?[A-Za-z_][\w]*\]?(?:\.[A-Za-z_][\w]*|\[\d+\])*)\s*(?:=|:)")
OPTION_NAMES = ("model", "combine", "tooth", "step_deg", "samples", "seed", "frames", "member", "chord_tol", "wg_angle",
                "exact_check", "confidence", "spec")


def field_of(message: str) -> str | None:
    """The form field a library message names: ``roller_radius=...`` -> ``design.roller_radius``."""
    m = _FIELD.match(message)
    if not m:
        return None
    name = m.group(1)
    if name.startswith("["):
        section, _, rest = name[1:].partition("]")
        rest = rest.lstrip(".")
        return f"{section}.{rest}" if rest else section
    head = re.split(r"[.\[]", name, maxsplit=1)[0]
    if head in Design.keys():
        return f"design.{name}"
    if head in OPTION_NAMES:
        return f"options.{name}"
    if head.startswith("--"):
        return f"options.{head[2:]}"
    return name


def user_error(message: str, field: str | None = None, status: int = 422) -> JSONResponse:
    return JSONResponse({"field": field if field is not None else field_of(message), "message": message}, status_code=status)


def _config_of(body, tables: dict | None = None, folder: Path | None = None, extra=REQUEST_KEYS) -> "object":
    """A validated :class:`~swingdrive.config.Config` from a request body ``{design, errors, tolerances, ...}``.

    The body is checked by :func:`swingdrive.web.validate.check_body` (known keys, sections are
    objects); a WG profile table must be an upload of this app (``tables``, in ``folder``), never a
    path (:func:`~swingdrive.web.validate.resolve_tables`).
    """
    body = check_body(body, SECTIONS, extra)
    data = {name: coerce(body[name]) for name in SECTIONS if body.get(name) is not None}
    names = {}
    if "errors" in data:
        data["errors"], names = resolve_tables(data["errors"], tables if tables is not None else {}, folder or Path("."))
    try:
        return parse_config(data)
    except SwingdriveError as exc:
        raise type(exc)(scrub(str(exc), names)) from None


def options_of(body) -> dict:
    opts = body.get("options") if isinstance(body, dict) else None
    if opts is None:
        return {}
    if not isinstance(opts, dict):
        raise ConfigError(f"[options]: must be a table (a JSON object), got {type(opts).__name__}")
    return coerce(opts)


def _int_option(opts, name, default, lo, hi):
    v = opts.get(name, default)
    if not is_real(v) or not (is_integer(v) or float(v).is_integer()):
        raise ConfigError(f"{name}={v!r}: must be an integer from {lo} to {hi}")
    v = int(v)
    if not lo <= v <= hi:
        raise ConfigError(f"{name}={v}: must be an integer from {lo} to {hi}")
    return v


def _float_option(opts, name, default, lo, hi, unit=""):
    v = opts.get(name, default)
    if not is_real(v) or not math.isfinite(v) or not lo <= v <= hi:
        raise ConfigError(f"{name}={v!r}: must be a number from {lo:g} to {hi:g}{f' {unit}' if unit else ''}")
    return float(v)


def _te_options(opts) -> dict:
    return {
        "model": _choice("model", opts.get("model", "linear"), MODELS),
        "combine": _choice("combine", opts.get("combine", "loaded"), COMBINES),
        "tooth": _int_option(opts, "tooth", 0, 0, 10_000),
        "step_deg": _float_option(opts, "step_deg", WEB_STEP_DEG, 0.05, 30.0, "deg"),
    }


def _errors_of(cfg):
    """The web page always sends its [errors] fields: all zero means an ideal drive (no paper fallback)."""
    from swingdrive.config import errors_from_table

    return errors_from_table(cfg.errors, cfg.design)


def _curve(res, name, label):
    """A TE curve as JSON: ring angle [deg], TE [arcsec] (null where the model is not valid)."""
    x = np.degrees(res.ring_angle)
    y = np.where(res.valid, res.te * ARCSEC_PER_RAD, np.nan)
    step = max(1, int(math.ceil(x.size / MAX_CURVE_POINTS)))
    return {"name": name, "label": label, "x": np.round(x[::step], 4), "y": np.round(y[::step], 5)}


# --- the Monte-Carlo job ---------------------------------------------------------------------------


class StudyJob:
    """A tolerance study running in a background thread; progress in assemblies, cancel between chunks."""

    def __init__(self, cfg, opts: dict):
        self.id = uuid.uuid4().hex[:12]
        self.cfg = cfg
        self.opts = opts
        self.total = opts["samples"]
        self.done = 0
        self.state = "running"
        self.message = ""
        self.result = None
        self.started = time.monotonic()
        self.elapsed = 0.0
        self.cancel_event = threading.Event()
        self.thread = threading.Thread(target=self._run, name=f"study-{self.id}", daemon=True)

    def start(self):
        self.thread.start()
        return self

    def cancel(self):
        self.cancel_event.set()

    def status(self) -> dict:
        return {
            "id": self.id, "state": self.state, "done": self.done, "total": self.total,
            "progress": self.done / self.total if self.total else 0.0, "message": self.message,
            "elapsed_s": (time.monotonic() - self.started) if self.state == "running" else self.elapsed,
            "result": self.result,
        }

    def _tick(self, done, total=None):
        self.done = min(done, self.total)  # a second histogram pass of a streamed run counts to 2 x samples
        if self.cancel_event.is_set():
            raise StudyCancelled()

    def _compute(self) -> dict:
        """The study and its result for the page (JSON-able); a subclass may run another study."""
        res = run_study(self.cfg, self.opts, self._tick)
        return study_json(res, self.opts)

    def _run(self):
        try:
            self.result = self._compute()
            self.state = "done"
        except StudyCancelled:
            self.state = "cancelled"
            self.message = f"cancelled after {self.done} of {self.total} assemblies"
        except SwingdriveError as exc:
            self.state = "error"
            self.message = str(exc)
        except Exception as exc:  # a bug: report it on the page, keep serving
            self.state = "error"
            self.message = f"internal error: {type(exc).__name__}: {exc}"
        finally:
            self.elapsed = time.monotonic() - self.started
            release_freed_memory()  # the study's chunk arrays: back to the OS, not kept by the allocator


def run_study(cfg, opts, tick):
    """:func:`~swingdrive.analysis.tolerance.monte_carlo` with ``tick(done, total)`` as its progress callback.

    The library calls it after every chunk (every assembly of the exact model); cancelling makes
    ``tick`` raise :class:`StudyCancelled`, which stops the run within about one chunk.
    """
    from swingdrive.analysis.tolerance import monte_carlo
    from swingdrive.config import tolerances_from_table

    spec = tolerances_from_table(cfg.tolerances, cfg.design)
    return monte_carlo(cfg.design, spec, samples=opts["samples"], seed=opts["seed"], model=opts["model"],
                           combine=opts["combine"], callback=tick)


def study_json(res, opts) -> dict:
    summ = res.summary()
    p2p = np.asarray(res.peak_to_peak) * ARCSEC_PER_RAD
    counts, edges = np.histogram(p2p, bins=HISTOGRAM_BINS)
    rows = []
    for name in ("peak_to_peak", "max_abs", "rms", "mean"):
        s = summ[f"{name}_deg"]
        rows.append({"metric": name, **{k: s[k] * 3600.0 for k in ("mean", "std", "p50", "p95", "p99")}})
    return {
        "samples": res.samples, "seed": res.seed, "model": res.model, "combine": res.combine,
        "table": rows, "histogram": {"counts": counts, "edges": edges},
        "jam_fraction": summ.get("jam_fraction"),
        "p95_arcsec": summ["peak_to_peak_deg"]["p95"] * 3600.0, "p99_arcsec": summ["peak_to_peak_deg"]["p99"] * 3600.0,
    }


# --- the application ------------------------------------------------------------------------------


def create_app(workdir: str | Path | None = None) -> FastAPI:
    """The web app. ``workdir``: folder for uploads and generated files (default: a temporary one)."""
    own_dir = workdir is None
    work = Path(tempfile.mkdtemp(prefix="swingdrive-web-")) if own_dir else Path(workdir)
    work.mkdir(parents=True, exist_ok=True)
    jobs: dict[str, StudyJob] = {}
    recordings: dict[str, Path] = {}
    tables: dict[str, Path] = {}  # uploaded WG profile tables, by id (validate.resolve_tables)

    def config_of(body, extra=REQUEST_KEYS):  # noqa: F811 (the module's, with this app's uploads)
        return _config_of(body, tables, work, extra)

    @asynccontextmanager
    async def lifespan(app):
        yield
        for job in jobs.values():
            job.cancel()
        if own_dir:
            shutil.rmtree(work, ignore_errors=True)

    app = FastAPI(title="swingdrive", version=__version__, lifespan=lifespan, docs_url=None, redoc_url=None)
    app.state.jobs = jobs
    app.state.recordings = recordings
    app.state.workdir = work
    app.state.tables = tables
    install(app, user_error)  # every failure answers {"field", "message"}; body size limits

    @app.exception_handler(SwingdriveError)
    async def _user_mistake(request, exc):  # never a server path in a message: the upload's id or name instead
        names = {str(p): tid for tid, p in tables.items()} | {str(p): p.name for p in recordings.values()}
        return user_error(scrub(str(exc), names).replace(str(work), "<app folder>"))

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

    def ok(obj) -> JSONResponse:
        return JSONResponse(to_jsonable(obj))

    # -- pages --
    @app.get("/", include_in_schema=False)
    def index():
        return FileResponse(STATIC / "index.html", media_type="text/html")

    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    from swingdrive.web.routes_ui import router as ui_router  # the page's views, config files, full study

    app.include_router(ui_router)
    from swingdrive.web.routes_explore import router as explore_router  # the design exploration tab

    app.include_router(explore_router)

    @app.get("/api/version")
    def version():
        return {"swingdrive": __version__}

    @app.get("/api/defaults")
    def defaults():
        """The paper's drive and study conditions, to fill the form."""
        from swingdrive.config import default_tolerance_table, paper_error_table

        return ok({
            "design": Design().to_dict(),
            "errors": paper_error_table(),
            "tolerances": default_tolerance_table(),
            "choices": {"motion_law": list(_motion_laws()), "ring_rotation": ["same", "opposite"]},
            "features": {"study": True, "rig": True},  # every part of the library is always there (the page's API keeps the field)
        })

    # -- design --
    @app.post("/api/design")
    def design(body: Any = Body(None)):
        from swingdrive.kinematics import design_summary

        cfg = config_of(body)
        return ok({"summary": design_summary(cfg.design)})

    @app.post("/api/te")
    def te(body: Any = Body(None)):
        cfg = config_of(body)
        o = _te_options(options_of(body))
        errors = _errors_of(cfg)
        results = D.te_by_group(cfg.design, errors, **o)
        from swingdrive.te.study import GROUP_LABELS

        curves = [_curve(r, name, GROUP_LABELS.get(name, name).split(" (")[0]) for name, r in results.items()]
        return ok({"options": o, "curves": curves, "table": D.te_table(results),
                   "message": "" if curves else "every error is zero: the drive has no transmission error"})

    @app.post("/api/drawing")
    def drawing(body: Any = Body(None)):
        from swingdrive.geometry import actual_profile
        from swingdrive.kinematics import mesh_state

        cfg = config_of(body)
        opts = options_of(body)
        n = _int_option(opts, "frames", DRAWING_FRAMES, 1, MAX_FRAMES)
        d = cfg.design
        u_wg = np.linspace(0.0, 2 * np.pi * d.waves, PROFILE_POINTS_PER_CYCLE * d.waves, endpoint=False)
        u_ring = np.linspace(0.0, 2 * np.pi * d.ring_teeth, PROFILE_POINTS_PER_CYCLE * d.ring_teeth, endpoint=False)
        phi = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        st = mesh_state(d, phi)
        r3 = lambda a: np.round(a, 3)  # noqa: E731  (1 um on screen is plenty)
        return ok({
            "movable_teeth": d.movable_teeth, "roller_radius": d.roller_radius, "distribution_radius": d.distribution_radius,
            "signed_ratio": d.signed_ratio,
            "wg_profile": r3(actual_profile(d, u_wg, "wg")), "ring_profile": r3(actual_profile(d, u_ring, "ring")),
            "frames": {
                "wg_angle_deg": np.degrees(phi), "ring_angle_deg": np.degrees(phi / d.signed_ratio),
                "O1": r3(st.O1), "O2": r3(st.O2), "M": r3(st.M), "N": r3(st.N), "lift": st.lift,
            },
        })

    # -- downloads --
    def _profile(fmt):
        def handler(body: Any = Body(None)):
            from swingdrive.io.export import export_profiles

            cfg = config_of(body)
            opts = options_of(body)
            member = _choice("member", opts.get("member", "both"), ("wg", "ring", "both"))
            tol = _float_option(opts, "chord_tol", 1e-3, 1e-6, 1.0, "mm")
            path = work / f"profile-{uuid.uuid4().hex[:8]}.{fmt}"
            export_profiles(cfg.design, path, fmt=fmt, member=member, chord_tol=tol)
            data = path.read_bytes()
            path.unlink(missing_ok=True)
            media = {"dxf": "application/dxf", "csv": "text/csv", "svg": "image/svg+xml"}[fmt]
            return Response(data, media_type=media, headers={"Content-Disposition": f'attachment; filename="swingdrive_profiles.{fmt}"'})

        return handler

    for fmt in ("dxf", "csv", "svg"):
        app.post(f"/api/profile.{fmt}")(_profile(fmt))

    @app.post("/api/report")
    def report(body: Any = Body(None)):
        from swingdrive.report import ReportOptions, build_report

        cfg = config_of(body)
        o = _te_options(options_of(body))
        rig_id = (body.get("rig_id") or None) if isinstance(body, dict) else None
        if rig_id is not None and (not isinstance(rig_id, str) or rig_id not in recordings):
            raise ConfigError(f"rig_id={shown(rig_id)}: no such uploaded recording (upload it again)")
        out = work / f"report-{uuid.uuid4().hex[:8]}.html"
        samples = _int_option(options_of(body), "samples", 5000, 1, MAX_STUDY_SAMPLES)
        build_report(cfg, out, recording=recordings.get(rig_id) if rig_id else None,
                     options=ReportOptions(samples=samples, paper_errors_if_empty=False, **o))
        data = out.read_bytes()
        out.unlink(missing_ok=True)
        return Response(data, media_type="text/html",
                        headers={"Content-Disposition": 'attachment; filename="swingdrive_report.html"'})

    # -- tolerance study --
    @app.post("/api/study")
    def study_start(body: Any = Body(None)):
        cfg = config_of(body)
        opts = options_of(body)
        model = _choice("model", opts.get("model", "linear"), MODELS)
        o = {
            "model": model,
            "combine": _choice("combine", opts.get("combine", "loaded"), DRIVE_COMBINES),
            "samples": _int_option(opts, "samples", 2000, 1, MAX_EXACT_SAMPLES if model == "exact" else MAX_STUDY_SAMPLES),
            "seed": _int_option(opts, "seed", 0, 0, 2**63 - 1),
        }
        from swingdrive.config import tolerances_from_table

        tolerances_from_table(cfg.tolerances, cfg.design)  # validate now: the error goes next to its field
        for old in [j for j in jobs.values() if j.state != "running"][:-20]:  # keep the last finished ones
            jobs.pop(old.id, None)
        job = StudyJob(cfg, o).start()
        jobs[job.id] = job
        return ok(job.status())

    def _job(job_id) -> StudyJob:
        if job_id not in jobs:
            raise ConfigError(f"study={job_id!r}: no such study (finished studies are kept for a while only)")
        return jobs[job_id]

    @app.get("/api/study/{job_id}")
    def study_status(job_id: str):
        return ok(_job(job_id).status())

    @app.post("/api/study/{job_id}/cancel")
    def study_cancel(job_id: str):
        job = _job(job_id)
        job.cancel()
        job.thread.join(timeout=5.0)
        return ok(job.status())

    # -- measured WG profile tables --
    @app.post("/api/table")
    def table_upload(file: UploadFile = File(...)):
        """A measured WG profile table (CSV ``angle_deg, deviation_mm``): its id names it in ``errors.wg_profile.table``."""
        from swingdrive.config import read_profile_table

        name = safe_filename(file.filename, "table.csv")
        tid = store_table(file.file.read(), tables, work)
        try:
            angle, value = read_profile_table(str(tables[tid]), "table", None)
        except SwingdriveError as exc:
            tables.pop(tid).unlink(missing_ok=True)
            return user_error(scrub(str(exc), {str(work / f"{tid}.csv"): name}), field="errors.wg_profile.table")
        return ok({"id": tid, "name": name, "rows": int(angle.size),
                   "max_abs_deviation_mm": float(np.max(np.abs(value)))})

    # -- rig recording --
    @app.post("/api/rig")
    def rig_upload(file: UploadFile = File(...), config: str = Form("{}")):
        import json

        from swingdrive.rig.analysis import analyze_file
        from swingdrive.rig.compare import compare_with_model

        try:
            body = json.loads(config or "{}")
        except (ValueError, RecursionError):
            raise ConfigError("config: the form field must be JSON") from None
        cfg = config_of(body, extra=("options",))
        o = _te_options(options_of(body))
        name = safe_filename(file.filename, "recording.csv")  # no folders, NUL bytes or 300-character names
        suffix = "".join(Path(name).suffixes[-2:]) if name.lower().endswith(".csv.gz") else Path(name).suffix
        if suffix.lower() not in (".csv", ".csv.gz", ".parquet", ".pq", ".gz"):
            return user_error(f"file={name!r}: a recording is a .csv, .csv.gz or .parquet file", field="rig.file")
        rid = uuid.uuid4().hex[:12]
        folder = work / f"rig-{rid}"
        folder.mkdir()
        path = folder / name  # the user's file name, so that messages and the report name it
        with path.open("wb") as fh:
            shutil.copyfileobj(file.file, fh)
        try:
            an = analyze_file(path, cfg.design)
        except SwingdriveError as exc:
            shutil.rmtree(folder, ignore_errors=True)
            return user_error(scrub(str(exc), {str(path): name}), field="rig.file")
        recordings[rid] = path
        summary = an.to_dict()
        summary["source"] = name
        out = {"id": rid, "summary": summary, "curves": [], "comparison": None, "message": ""}
        combine = "loaded" if o["combine"] == "single" else o["combine"]
        c = compare_with_model(an, cfg.design, _errors_of(cfg), model=o["model"], combine=combine)
        step = max(1, int(math.ceil(c.angle_deg.size / MAX_CURVE_POINTS)))
        out["comparison"] = c.to_dict()
        out["curves"] = [
            {"name": "rig", "label": "rig, synchronous average (zero mean)", "x": c.angle_deg[::step], "y": c.measured_deg[::step] * 3600.0},
            {"name": "model", "label": f"model {c.model}, {c.combine} (zero mean, shifted {c.shift_deg:+.3g} deg)",
             "x": c.angle_deg[::step], "y": c.model_deg[::step] * 3600.0},
        ]
        return ok(out)

    return app


def _motion_laws():
    from swingdrive.motion import MOTION_LAWS

    return MOTION_LAWS


config_of = _config_of  # a request body to a Config, without uploads (tests, other callers)
