"""Request checks of the web app: what a request may contain, and one error form for every failure.

The app is local and has no authentication (docs/webapp.md), so it treats every request as
untrusted input:

* A request never names a file on the server. A measured WG profile table (``errors.wg_profile.table``)
  is either the id of a table uploaded to ``POST /api/table`` (kept in the app's own folder) or the
  table's text itself, ``{"csv": "angle_deg,deviation_mm\\n..."}``; a path is refused
  (:func:`resolve_tables`). Messages name the upload, never the server path, and never quote a
  file's content (:func:`swingdrive.te.errors.read_profile_table` reports line numbers only).
* The body is a JSON object whose keys are the config sections plus the request's own keys
  (``options``, ``rig_id``); an unknown key, or a section that is not an object, is a 422 naming
  it (:func:`check_body`), never silently the paper's drive.
* Sizes are bounded: the body (:data:`MAX_JSON_BYTES`, :data:`MAX_UPLOAD_BYTES`), its nesting
  (:data:`MAX_NESTING`), an upload's file name (:func:`safe_filename`).
* Every error, including a malformed multipart body, an unknown route and a bug, answers
  ``{"field": ..., "message": ...}`` (:func:`install`).
"""

from __future__ import annotations

import difflib
import re
import uuid
from pathlib import Path

from swingdrive.exceptions import ConfigError, cut_message, shown

MAX_JSON_BYTES = 8 * 2**20  # [bytes] a drive's tables are a few kB; a measured profile table ~1 MB
MAX_UPLOAD_BYTES = 512 * 2**20  # [bytes] a rig recording: ~30 min at 20 kHz as CSV.gz
MAX_NESTING = 32  # deepest JSON nesting accepted; a request nests 4 deep
MAX_NAME_CHARS = 120  # characters of an uploaded file's name kept (the suffix is kept whole)
REQUEST_KEYS = ("options", "rig_id")  # keys of a request body besides the config sections
TABLE_ID = re.compile(r"^table-[0-9a-f]{12}$")


def depth_of(value, limit: int = MAX_NESTING) -> int:
    """Nesting depth of a JSON value, counted without recursion (stops past ``limit``)."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        node, d = stack.pop()
        if isinstance(node, (dict, list)):
            deepest = max(deepest, d)
            if deepest > limit:
                return deepest
            stack.extend((v, d + 1) for v in (node.values() if isinstance(node, dict) else node))
    return deepest


def check_body(body, sections, extra=REQUEST_KEYS) -> dict:
    """``body`` if it is a JSON object of known keys whose sections are objects; else :class:`ConfigError`.

    ``sections``: the config sections the endpoint reads; ``extra``: its other keys. ``null`` for a
    section means absent; an empty body is refused.
    """
    if not isinstance(body, dict):
        raise ConfigError(f"request: the body must be a JSON object {{design, errors, tolerances, options}}, "
                          f"got {'nothing' if body is None else type(body).__name__}")
    if depth_of(body) > MAX_NESTING:
        raise ConfigError(f"request: nested more than {MAX_NESTING} deep")
    allowed = tuple(sections) + tuple(extra)
    for key in body:
        if key not in allowed:
            hint = difflib.get_close_matches(str(key), allowed, n=1)
            did = f" (did you mean {hint[0]!r}?)" if hint else ""
            raise ConfigError(f"{key}: unknown key {shown(key)} of the request{did}; valid keys: {', '.join(allowed)}")
    for key in tuple(sections) + ("options",):
        value = body.get(key)
        if value is not None and not isinstance(value, dict):
            raise ConfigError(f"[{key}]: must be a table (a JSON object), got {type(value).__name__} {shown(value)}")
    return body


def safe_filename(name, default: str = "upload") -> str:
    """An uploaded file's name fit to store and to show: no folders, no NUL or control characters,
    at most :data:`MAX_NAME_CHARS` characters with its ending (``.csv.gz``) kept."""
    name = Path(str(name or "").replace("\\", "/")).name
    name = re.sub(r"[\x00-\x1f\x7f]", "", name).strip().lstrip(".")
    if not name:
        return default
    if len(name) > MAX_NAME_CHARS:
        m = re.search(r"(\.[A-Za-z0-9]{1,8}){1,2}$", name)
        suffix = m.group(0) if m else ""
        name = name[: MAX_NAME_CHARS - len(suffix)] + suffix
    return name


def resolve_tables(errors: dict, tables: dict, folder: Path) -> tuple[dict, dict]:
    """``errors`` with every WG profile ``table`` replaced by the path of its upload in ``folder``.

    Returns the new table and ``{server path: name shown}`` to take server paths out of messages.
    ``tables`` maps upload ids to their paths. An inline ``{"csv": text}`` is stored as a new upload.
    """
    wp = errors.get("wg_profile") if isinstance(errors, dict) else None
    if not isinstance(wp, dict) or "table" not in wp:
        return errors, {}
    value, where = wp["table"], "errors.wg_profile.table"
    if isinstance(value, dict) and set(value) == {"csv"} and isinstance(value["csv"], str):
        tid = store_table(value["csv"].encode("utf-8"), tables, folder)
    elif isinstance(value, str) and TABLE_ID.match(value.strip()):
        tid = value.strip()
        if tid not in tables:
            raise ConfigError(f"{where}={shown(value)}: no such uploaded table (upload it again)")
    else:
        raise ConfigError(f"{where}={shown(value)}: give the id of a table uploaded to /api/table, or the table "
                          f"itself as {{\"csv\": \"angle_deg,deviation_mm ...\"}}; a request cannot name a file "
                          f"on the server")
    errors = dict(errors)
    errors["wg_profile"] = {**wp, "table": str(tables[tid])}
    return errors, {str(tables[tid]): tid}


def store_table(data: bytes, tables: dict, folder: Path) -> str:
    """Store an uploaded profile table in the app's folder; return its id."""
    if len(data) > MAX_JSON_BYTES:
        raise ConfigError(f"table: {len(data)} bytes, more than the {MAX_JSON_BYTES // 2**20} MiB a profile table may have")
    tid = f"table-{uuid.uuid4().hex[:12]}"
    path = Path(folder) / f"{tid}.csv"
    path.write_bytes(data)
    tables[tid] = path
    return tid


def scrub(message: str, names: dict) -> str:
    """``message`` with server paths replaced by the names the user knows them by, and cut."""
    for path, name in names.items():
        message = message.replace(repr(path), repr(name)).replace(path, name)
    return cut_message(message)


def install(app, user_error) -> None:
    """Handlers that give every failure the ``{"field", "message"}`` body, and the size limits."""
    from fastapi.responses import JSONResponse
    from starlette.exceptions import HTTPException as StarletteHTTPException

    @app.exception_handler(StarletteHTTPException)
    async def _http(request, exc):  # unknown route, wrong method, malformed multipart body ...
        detail = exc.detail if isinstance(exc.detail, str) else "bad request"
        if exc.status_code == 400 and "multipart" in str(request.headers.get("content-type", "")):
            detail = f"request: the multipart form could not be read ({detail})"
        return JSONResponse({"field": None, "message": cut_message(f"request: {detail}" if not detail.startswith("request")
                                                                    else detail)},
                            status_code=exc.status_code, headers=getattr(exc, "headers", None))

    @app.exception_handler(RecursionError)
    async def _deep(request, exc):
        return user_error(f"request: nested more than {MAX_NESTING} deep", field=None)

    @app.middleware("http")
    async def _limit_size(request, call_next):
        length = request.headers.get("content-length")
        kind = str(request.headers.get("content-type", ""))
        limit = MAX_UPLOAD_BYTES if kind.startswith("multipart/") else MAX_JSON_BYTES
        if length is not None:
            try:
                n = int(length)
            except ValueError:
                return JSONResponse({"field": None, "message": "request: invalid Content-Length"}, status_code=400)
            if n > limit:
                return JSONResponse({"field": None, "message": f"request: the body has {n} bytes, more than the "
                                     f"{limit // 2**20} MiB this endpoint accepts"}, status_code=413)
        return await call_next(request)


def release_freed_memory() -> None:
    """Hand memory freed by Python back to the operating system (glibc ``malloc_trim``; a no-op elsewhere).

    A study allocates chunk arrays of tens of MB from the worker threads' malloc arenas; glibc keeps
    freed arena memory for reuse, so a long-running server's resident size would creep up by the
    arenas' high-water marks (measured: ~10 MB per cancelled 2e6-assembly study under load) although
    Python holds nothing (tracemalloc: no growth). Trimming after each study keeps it level.
    """
    import ctypes
    import ctypes.util

    global _LIBC
    if _LIBC is None:
        name = ctypes.util.find_library("c")
        try:
            _LIBC = ctypes.CDLL(name) if name else False
        except OSError:
            _LIBC = False
    trim = getattr(_LIBC, "malloc_trim", None) if _LIBC else None
    if trim is not None:
        trim(0)


_LIBC = None
