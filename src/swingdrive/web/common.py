"""What every router of the web app shares: request parsing, option checks, the error body, JSON answers.

The routers (``routes_*.py``) import this module and :mod:`swingdrive.web.validate`; the
application (:mod:`swingdrive.web.app`) imports the routers, never the reverse. It owns:

* the parsing of a request: :func:`coerce` (form text to numbers), :func:`config_of` (a request
  body to a validated :class:`~swingdrive.config.Config`), :func:`options_of` and the option
  checks (:func:`int_option`, :func:`float_option`, :func:`te_options`), :func:`errors_of`;
* the error body ``{"field", "message"}`` (:func:`user_error`, :func:`field_of`: the form field a
  library message names);
* the two JSON answers: :func:`ok_json` (the library's values through
  :func:`~swingdrive.io.jsonable.to_jsonable`) and :func:`ok` (the same with a fast path for float
  arrays, compact), and :func:`curve` (a TE curve as the page draws it);
* the per-app state (:class:`WebContext`: the work folder, uploads, study jobs) that the router
  factories receive; each app made by :func:`~swingdrive.web.app.create_app` has its own.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fastapi.responses import JSONResponse, Response

from swingdrive import resolution as _res
from swingdrive.config import SECTIONS, parse_config
from swingdrive.constants import ARCSEC_PER_RAD, COMBINES, MODELS
from swingdrive.design import Design
from swingdrive.exceptions import ConfigError, SwingdriveError
from swingdrive.io.jsonable import to_jsonable
from swingdrive.validation import check_choice as choice
from swingdrive.validation import is_integer, is_real
from swingdrive.web.validate import REQUEST_KEYS, check_body, resolve_tables, scrub

STATIC = Path(__file__).with_name("static")
DRAWING_FRAMES = 180  # frames of the animation over one WG revolution: 2 deg steps, smooth at 30 fps
MAX_FRAMES = 720
PROFILE_POINTS_PER_CYCLE = 120  # points per WG lobe / ring tooth space in the drawing: smooth on screen
WEB_STEP_DEG = 1.0  # WG step of the TE curves [deg]: 2160 points per ring revolution of the paper drive
MAX_CURVE_POINTS = 4000  # points sent per curve; the page draws them as one SVG polyline
MAX_STUDY_SAMPLES = 2_000_000  # about a minute of the fast Monte Carlo: a study the page can still wait for
MAX_EXACT_SAMPLES = 2_000  # the exact model solves every assembly (~0.2 s each)
HISTOGRAM_BINS = 40
KEEP_FINISHED_JOBS = 20  # finished studies kept per app (their results can still be read and reported)

# The model's resolution (swingdrive.resolution, shared with the CLI and the report): TE below
# 1e-6 arcsec is round-off (the exact solver converges angles to 2e-8 arcsec, cancelling
# first-order terms leave ~1e-13 arcsec), and so is a Sobol index below 1e-6.
RESOLUTION_ARCSEC = _res.TE_RESOLUTION_ARCSEC
INDEX_RESOLUTION = _res.INDEX_RESOLUTION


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
    """The error body ``{"field", "message"}`` (``field`` by default the one the message names), HTTP 422."""
    return JSONResponse({"field": field if field is not None else field_of(message), "message": message}, status_code=status)


def config_of(body, tables: dict | None = None, folder: Path | None = None, extra=REQUEST_KEYS) -> "object":
    """A validated :class:`~swingdrive.config.Config` from a request body ``{design, errors, tolerances, ...}``.

    The body is checked by :func:`swingdrive.web.validate.check_body` (known keys, sections are
    objects); a WG profile table must be an upload of this app (``tables``, in ``folder``), never a
    path (:func:`~swingdrive.web.validate.resolve_tables`). Without ``tables`` no upload is known
    (the page's own endpoints call it so: the page sends no uploaded tables).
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


def body_object(body, key: str, rule: str) -> dict:
    """The request's ``key`` object, form text coerced (``{}`` when absent); anything but an object is a
    :class:`ConfigError` ``"{rule}, got {type}"``."""
    value = body.get(key) if isinstance(body, dict) else None
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ConfigError(f"{rule}, got {type(value).__name__}")
    return coerce(value)


def options_of(body) -> dict:
    """The request's ``options`` object, form text coerced (``{}`` when absent)."""
    return body_object(body, "options", "[options]: must be a table (a JSON object)")


def int_option(opts, name, default, lo, hi):
    """``opts[name]`` (default ``default``) as an integer in ``[lo, hi]``; else a ConfigError naming it."""
    v = opts.get(name, default)
    if not is_real(v) or not (is_integer(v) or float(v).is_integer()):
        raise ConfigError(f"{name}={v!r}: must be an integer from {lo} to {hi}")
    v = int(v)
    if not lo <= v <= hi:
        raise ConfigError(f"{name}={v}: must be an integer from {lo} to {hi}")
    return v


def float_option(opts, name, default, lo, hi, unit=""):
    """``opts[name]`` (default ``default``) as a finite number in ``[lo, hi]`` [``unit``]."""
    v = opts.get(name, default)
    if not is_real(v) or not math.isfinite(v) or not lo <= v <= hi:
        raise ConfigError(f"{name}={v!r}: must be a number from {lo:g} to {hi:g}{f' {unit}' if unit else ''}")
    return float(v)


def te_options(opts) -> dict:
    """The TE options of a request: ``model``, ``combine``, ``tooth`` and ``step_deg`` [deg], checked."""
    return {
        "model": choice("model", opts.get("model", "linear"), MODELS),
        "combine": choice("combine", opts.get("combine", "loaded"), COMBINES),
        "tooth": int_option(opts, "tooth", 0, 0, 10_000),
        "step_deg": float_option(opts, "step_deg", WEB_STEP_DEG, 0.05, 30.0, "deg"),
    }


def errors_of(cfg):
    """The web page always sends its [errors] fields: all zero means an ideal drive (no paper fallback)."""
    return cfg.error_set()


def load_spec_of(body):
    """The ``[load]`` table of a request (form text coerced, empty fields dropped), parsed by :mod:`swingdrive.load`.

    Returns the :class:`~swingdrive.load.LoadSpec` and the coerced table.
    """
    from swingdrive.config import load_spec_from_table

    t = body.get("load") if isinstance(body, dict) else None
    t = coerce({k: v for k, v in (t or {}).items() if v not in ("", None)}) if isinstance(t, dict) else t
    return load_spec_from_table(t or {}), (t or {})


def rig_id_of(body):
    """The request's ``rig_id`` (an uploaded recording's id), ``None`` when absent or empty."""
    return (body.get("rig_id") or None) if isinstance(body, dict) else None


# --- answers --------------------------------------------------------------------------------------


def curve(res, name, label):
    """A TE curve as JSON: ring angle [deg], TE [arcsec] (null where the model is not valid)."""
    x = np.degrees(res.ring_angle)
    y = np.where(res.valid, res.te * ARCSEC_PER_RAD, np.nan)
    step = max(1, int(math.ceil(x.size / MAX_CURVE_POINTS)))
    return {"name": name, "label": label, "x": np.round(x[::step], 4), "y": np.round(y[::step], 5)}


def group_label(name: str) -> str:
    """The short label of an error group (:data:`swingdrive.te.study.GROUP_LABELS` without its bracket)."""
    from swingdrive.te.study import GROUP_LABELS

    return GROUP_LABELS.get(name, name).split(" (")[0]


def below_resolution(x, floor=RESOLUTION_ARCSEC):
    """Values with ``|x| < floor`` as exact zeros (NaN kept)."""
    a = np.asarray(x, dtype=float)
    return np.where(np.abs(a) < floor, 0.0, a)


def ok_json(obj) -> JSONResponse:
    """``obj`` as a JSON answer through :func:`~swingdrive.io.jsonable.to_jsonable` (the basic endpoints)."""
    return JSONResponse(to_jsonable(obj))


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
    """``obj`` as a compact JSON answer, float arrays converted in C (:func:`_fast`; the page's endpoints)."""
    return Response(json.dumps(_fast(obj), allow_nan=False, separators=(",", ":")), media_type="application/json")


def attachment(data: bytes, media_type: str, filename: str) -> Response:
    """A download: ``data`` with ``Content-Disposition: attachment; filename="..."``."""
    return Response(data, media_type=media_type, headers={"Content-Disposition": f'attachment; filename="{filename}"'})


# --- per-app state --------------------------------------------------------------------------------


@dataclass
class WebContext:
    """The state of one app: its work folder, uploaded recordings and tables, study jobs.

    ``work`` is removed at shutdown when the app made it (``own_dir``). Router factories receive
    the context; it is also ``app.state.ctx`` (and its parts ``app.state.jobs``, ``recordings``,
    ``tables``, ``workdir``).
    """

    work: Path
    own_dir: bool = False
    jobs: dict = field(default_factory=dict)  # StudyJob by id
    recordings: dict = field(default_factory=dict)  # uploaded rig recordings: path by id
    tables: dict = field(default_factory=dict)  # uploaded WG profile tables, by id (validate.resolve_tables)

    def config_of(self, body, extra=REQUEST_KEYS):
        """:func:`config_of` with this app's uploaded tables."""
        return config_of(body, self.tables, self.work, extra)

    def add_job(self, job):
        """Keep ``job`` (started), forgetting all but the last :data:`KEEP_FINISHED_JOBS` finished ones."""
        for old in [j for j in self.jobs.values() if j.state != "running"][:-KEEP_FINISHED_JOBS]:
            self.jobs.pop(old.id, None)
        self.jobs[job.id] = job
        return job

    def job(self, job_id):
        """The study ``job_id``; a ConfigError when it is not (or no longer) kept."""
        if job_id not in self.jobs:
            raise ConfigError(f"study={job_id!r}: no such study (finished studies are kept for a while only)")
        return self.jobs[job_id]

    def recording(self, rig_id):
        """The path of the uploaded recording ``rig_id`` (``None`` for none)."""
        return self.recordings.get(rig_id) if rig_id else None
