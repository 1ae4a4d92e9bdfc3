"""The upload endpoints: measured WG profile tables and rig recordings, compared with the model.

* ``POST /api/table``: a measured WG profile table (CSV ``angle_deg, deviation_mm``), kept in the
  app's folder; its id names it in ``errors.wg_profile.table`` (:mod:`swingdrive.web.validate`);
* ``POST /api/rig``: a rig recording (CSV, CSV.gz or Parquet) analysed by
  :func:`swingdrive.rig.analysis.analyze_file` and compared with the model
  (:func:`swingdrive.rig.compare.compare_with_model`); its id can be given to the report;
* ``POST /api/rig/mapped``: the same with the page's column mapping; messages name the page's
  controls (:data:`PAGE_CONTROLS`), not the CLI's options.

Uploads live in the app's :class:`~swingdrive.web.common.WebContext` (:func:`make_router`).
"""

from __future__ import annotations

import json
import math
import re
import shutil
import uuid
from pathlib import Path

import numpy as np
from fastapi import APIRouter, File, Form, UploadFile

from swingdrive.exceptions import ConfigError, SwingdriveError
from swingdrive.validation import is_integer
from swingdrive.web.common import (
    MAX_CURVE_POINTS,
    WebContext,
    coerce,
    errors_of,
    ok,
    ok_json,
    options_of,
    te_options,
    user_error,
)
from swingdrive.web.validate import safe_filename, scrub, store_table

RECORDING_SUFFIXES = (".csv", ".csv.gz", ".parquet", ".pq", ".gz")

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
    """A library message with the CLI's option names replaced by the page's controls."""
    for cli, page in PAGE_CONTROLS.items():
        msg = msg.replace(cli, page)
    return msg


def comparison(an, cfg, o: dict, rid: str, name: str) -> dict:
    """The answer to a rig upload: the analysis summary, the comparison with the model and both curves.

    The rig measures the whole drive: ``combine="single"`` is compared as ``loaded``. The curves
    are ring angle [deg] against TE [arcsec], at most :data:`MAX_CURVE_POINTS` points each.
    """
    from swingdrive.rig.compare import compare_with_model

    summary = an.to_dict()
    summary["source"] = name
    out = {"id": rid, "summary": summary, "curves": [], "comparison": None, "message": ""}
    combine = "loaded" if o["combine"] == "single" else o["combine"]
    c = compare_with_model(an, cfg.design, errors_of(cfg), model=o["model"], combine=combine)
    k = max(1, int(math.ceil(c.angle_deg.size / MAX_CURVE_POINTS)))
    out["comparison"] = c.to_dict()
    out["curves"] = [
        {"name": "rig", "label": "rig, synchronous average (zero mean)", "x": c.angle_deg[::k], "y": c.measured_deg[::k] * 3600.0},
        {"name": "model", "label": f"model {c.model}, {c.combine} (zero mean, shifted {c.shift_deg:+.3g} deg)",
         "x": c.angle_deg[::k], "y": c.model_deg[::k] * 3600.0},
    ]
    return out


def _store(ctx: WebContext, file, name: str) -> tuple[str, Path, Path]:
    """The upload copied to ``rig-<id>/name`` in the work folder: ``(id, folder, path)``."""
    rid = uuid.uuid4().hex[:12]
    folder = ctx.work / f"rig-{rid}"
    folder.mkdir()
    path = folder / name  # the user's file name, so that messages and the report name it
    with path.open("wb") as fh:
        shutil.copyfileobj(file.file, fh)
    return rid, folder, path


def _counts_per_line(m: dict) -> int:
    """The mapping's encoder counts per line (default 4, plain quadrature)."""
    cpl = m.get("counts_per_line") or 4
    if not is_integer(cpl) or cpl < 1:
        raise ConfigError(f"rig.counts_per_line={cpl!r}: must be a positive integer (4 for plain quadrature)")
    return cpl


def _read_options(m: dict, cpl: int):
    """:class:`~swingdrive.rig.io.ReadOptions` from the page's column mapping and ``cpl`` counts per line."""
    from swingdrive.rig.io import Encoder, ReadOptions

    def col(key, default):
        v = m.get(key)
        return default if v in (None, "") else str(v)

    def lines(key):
        v = m.get(key)
        if v in (None, ""):
            return None
        if not is_integer(v) or v < 1:
            raise ConfigError(f"rig.{key}={v!r}: encoder lines per revolution must be a positive integer")
        return v

    return ReadOptions(time_col=col("time_col", "time_s"), input_col=col("input_col", None), output_col=col("output_col", None),
                       input_encoder=Encoder(lines("input_lines"), cpl), output_encoder=Encoder(lines("output_lines"), cpl))


def make_router(ctx: WebContext) -> APIRouter:
    """The upload endpoints of the app whose state (work folder, tables, recordings) is ``ctx``."""
    router = APIRouter()
    work, tables, recordings = ctx.work, ctx.tables, ctx.recordings

    @router.post("/api/table")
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
        return ok_json({"id": tid, "name": name, "rows": int(angle.size),
                        "max_abs_deviation_mm": float(np.max(np.abs(value)))})

    @router.post("/api/rig")
    def rig_upload(file: UploadFile = File(...), config: str = Form("{}")):
        from swingdrive.rig.analysis import analyze_file

        try:
            body = json.loads(config or "{}")
        except (ValueError, RecursionError):
            raise ConfigError("config: the form field must be JSON") from None
        cfg = ctx.config_of(body, extra=("options",))
        o = te_options(options_of(body))
        name = safe_filename(file.filename, "recording.csv")  # no folders, NUL bytes or 300-character names
        suffix = "".join(Path(name).suffixes[-2:]) if name.lower().endswith(".csv.gz") else Path(name).suffix
        if suffix.lower() not in RECORDING_SUFFIXES:
            return user_error(f"file={name!r}: a recording is a .csv, .csv.gz or .parquet file", field="rig.file")
        rid, folder, path = _store(ctx, file, name)
        try:
            an = analyze_file(path, cfg.design)
        except SwingdriveError as exc:
            shutil.rmtree(folder, ignore_errors=True)
            return user_error(scrub(str(exc), {str(path): name}), field="rig.file")
        recordings[rid] = path
        return ok_json(comparison(an, cfg, o, rid, name))

    @router.post("/api/rig/mapped")
    def rig_mapped(file: UploadFile = File(...), config: str = Form("{}"), mapping: str = Form("{}")):
        """:func:`swingdrive.rig.analysis.analyze_file` with the page's column mapping, then the comparison."""
        from swingdrive.rig import analysis as rig

        try:
            body = json.loads(config or "{}")
            m = coerce(json.loads(mapping or "{}"))
        except ValueError:
            raise ConfigError("config: the form field must be JSON") from None
        if not isinstance(m, dict):
            raise ConfigError("mapping: must be a JSON object")
        cfg = ctx.config_of(body)
        o = te_options(options_of(body))
        cpl = _counts_per_line(m)
        try:
            ropts = _read_options(m, cpl)
        except SwingdriveError as exc:
            return user_error(page_message(str(exc)), field="rig.mapping")
        name = Path(file.filename or "recording.csv").name
        if not name.lower().endswith(RECORDING_SUFFIXES):
            return user_error(f"file={name!r}: a recording is a .csv, .csv.gz or .parquet file", field="rig.file")
        rid, folder, path = _store(ctx, file, re.sub(r"[^\w.\-]", "_", name))
        try:
            an = rig.analyze_file(path, cfg.design, ropts)
        except SwingdriveError as exc:
            shutil.rmtree(folder, ignore_errors=True)
            msg = page_message(str(exc).replace(str(path), name))
            field = "rig.mapping" if "column" in msg else "rig.file"
            return user_error(msg, field=field)
        recordings[rid] = path
        out = comparison(an, cfg, o, rid, name)
        if o["combine"] == "single":
            out["message"] = "the rig measures the whole drive: the model is compared as 'loaded' (all driving teeth), not 'single'"
        return ok(out)

    return router
