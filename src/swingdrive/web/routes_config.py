"""The page's TOML config files: the whole form written as a config, and a config file read into the form.

* ``POST /api/config.toml``: the form's validated tables as a TOML file (:func:`dumps_toml`),
  through :mod:`swingdrive.config` (the same parsing and validation as ``swingdrive ... --config``):
  a file the page writes always loads;
* ``POST /api/config/load``: a TOML config file -> its validated tables for the form.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fastapi import APIRouter, Body, File, UploadFile
from fastapi.responses import Response

from swingdrive.config import loads_config, validate_config
from swingdrive.exceptions import ConfigError
from swingdrive.io.jsonable import to_jsonable
from swingdrive.web.common import config_of, load_spec_of, ok

router = APIRouter()

def dumps_toml(data: dict) -> str:
    """A config ``{section: table}`` as TOML text (:func:`swingdrive.io.toml_text.dumps_config`)."""
    from swingdrive.io.toml_text import dumps_config

    return dumps_config(data, "swingdrive configuration (lengths mm, angles deg), written by the web app")


def config_tables(body) -> dict:
    """The validated tables of a request body: what a TOML file of the form holds."""
    cfg = config_of(body)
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
    return ok({"name": name, "design": cfg.design.to_dict(), "errors": cfg.errors, "tolerances": cfg.tolerances, "rig": cfg.rig,
               "load": cfg.load_table})  # the [load] table as written, for the form
