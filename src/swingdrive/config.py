"""Configuration files (TOML): ``[design]``, ``[errors]``, ``[tolerances]``, ``[rig]``, ``[load]``, ``[report]``.

One file describes a drive and what is wrong with it. Every key is checked: an unknown or
misspelt key is an error that names it and lists the valid ones, never silently ignored. An empty
or absent ``[design]`` is the paper's drive (Wei 2020, sect. 5). The sections ``[errors]`` and
``[tolerances]`` are parsed by :mod:`swingdrive.te.errors` and
:mod:`swingdrive.analysis.tolerance`; this module only reads the file and dispatches.
"""

from __future__ import annotations

import difflib
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from swingdrive.design import Design
from swingdrive.exceptions import ConfigError, shown
from swingdrive.validation import is_integer, is_real

SECTIONS = ("design", "errors", "tolerances", "rig", "load", "report")
MAX_CONFIG_BYTES = 10 * 2**20  # [bytes] a config is a few kB; a larger file is a data file given by mistake
MAX_NESTING = 32  # deepest array/table nesting read; the deepest real config nests ~3


def check_keys(table: dict, allowed, where: str) -> None:
    """Raise :class:`ConfigError` for any key of ``table`` not in ``allowed``."""
    for key in table:
        if key not in allowed:
            hint = difflib.get_close_matches(key, list(allowed), n=1)
            did = f" (did you mean {hint[0]!r}?)" if hint else ""
            raise ConfigError(f"{where}: unknown key {key!r}{did}; valid keys: {', '.join(allowed)}")


def require_number(value, where: str, *, unit: str = "", allow_negative: bool = True) -> float:
    """A finite real number, or :class:`ConfigError` naming ``where``."""
    if not is_real(value):
        raise ConfigError(f"{where}={value!r}: must be a number{f' [{unit}]' if unit else ''}")
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(f"{where}={value}: must be finite")
    if not allow_negative and value < 0:
        raise ConfigError(f"{where}={value:g}{f' {unit}' if unit else ''}: must not be negative")
    return value


def design_from_table(table: dict | None) -> Design:
    """Build a validated :class:`Design` from a ``[design]`` table (missing keys take the paper's values)."""
    table = dict(table or {})
    check_keys(table, Design.keys(), "[design]")
    return Design(**table)


@dataclass
class Config:
    """A parsed configuration: the design plus the raw tables of the other sections."""

    design: Design
    errors: dict = field(default_factory=dict)
    tolerances: dict = field(default_factory=dict)
    rig: dict = field(default_factory=dict)
    path: Path | None = None
    load: Any = None  # the parsed [load] table, a swingdrive.load.LoadSpec (defaults when absent)
    report: dict = field(default_factory=dict)  # title block and requirements of a report (swingdrive.report.meta)


def parse_config(data: dict, path: Path | None = None) -> Config:
    check_keys(data, SECTIONS, f"config {path}" if path else "config")
    for name in SECTIONS:
        if name in data and not isinstance(data[name], dict):
            raise ConfigError(f"[{name}] must be a table, got {type(data[name]).__name__}")
    return Config(
        design=design_from_table(data.get("design")),
        errors=dict(data.get("errors", {})),
        tolerances=dict(data.get("tolerances", {})),
        rig=dict(data.get("rig", {})),
        path=path,
        load=load_spec_from_table(data.get("load")),
        report=dict(data.get("report", {})),
    )


def load_spec_from_table(table):
    """Parse the ``[load]`` table into a :class:`swingdrive.load.LoadSpec` (see :mod:`swingdrive.load.spec`)."""
    from swingdrive.load.spec import load_spec_from_table as parse

    return parse(table)


def load_config(path: str | Path | None) -> Config:
    """Read a TOML config; ``None`` gives the paper's drive with no errors.

    Every section is parsed now, not only ``[design]``
    (:func:`validate_config`), so that a misspelt key of ``[errors]``, ``[tolerances]`` or ``[rig]``
    is an error whichever command reads the file, never silently ignored by a command that
    does not use that section.
    """
    if path is None:
        return parse_config({})
    path = Path(path)
    try:
        if path.is_dir():
            raise ConfigError(f"config={shown(str(path))}: is a directory, expected a TOML file")
        if not path.exists():
            raise ConfigError(f"config={shown(str(path))}: no such file")
        if not path.is_file():
            raise ConfigError(f"config={shown(str(path))}: not a regular file (a device, pipe or socket); give a TOML file")
        if path.stat().st_size > MAX_CONFIG_BYTES:
            raise ConfigError(f"config={shown(str(path))}: {path.stat().st_size} bytes, larger than the "
                              f"{MAX_CONFIG_BYTES // 2**20} MiB a config may have (a data file given as the config?)")
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"config={shown(str(path))}: cannot be read ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"config={str(path)!r}: not a TOML text file (it is not UTF-8 text; binary data?)") from None
    data = _toml(text, f"config={shown(str(path))}")
    return validate_config(parse_config(data, path))


def _toml(text: str, where: str) -> dict:
    """``tomllib.loads`` with every failure a :class:`ConfigError` (a 500-deep array overflows the
    parser's recursion: it is refused, as is any nesting deeper than :data:`MAX_NESTING`)."""
    depth, deepest = 0, 0
    for ch in text:  # brackets inside strings count too: an upper bound is all that is needed
        if ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth = max(depth - 1, 0)
    if deepest > MAX_NESTING:
        raise ConfigError(f"{where}: arrays or tables nested {deepest} deep; a config needs at most {MAX_NESTING}")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: not valid TOML ({exc})") from None
    except RecursionError:
        raise ConfigError(f"{where}: nested too deeply to read") from None


def validate_config(cfg: Config) -> Config:
    """Parse every section of ``cfg`` once, so that any bad key or value raises :class:`ConfigError` now.

    ``[errors]``, ``[tolerances]`` and ``[rig]`` are parsed by their own packages (imported here
    when needed, to keep this module light); a broken import is an error, never a skipped check.
    """
    import importlib

    base = cfg.path.parent if cfg.path else None
    checks = (
        ("errors", "swingdrive.te.errors", "errors_from_table", lambda f: f(cfg.errors, cfg.design, base_dir=base)),
        ("tolerances", "swingdrive.analysis.tolerance", "tolerances_from_table", lambda f: f(cfg.tolerances, cfg.design)),
        ("rig", "swingdrive.rig.virtual", "rig_from_options", lambda f: f(cfg.rig)),
        ("report", "swingdrive.report.meta", "report_meta_from_table", lambda f: f(cfg.report)),
    )
    for section, module, name, call in checks:
        if getattr(cfg, section):
            call(getattr(importlib.import_module(module), name))
    return cfg


def loads_config(text: str) -> Config:
    """Parse a TOML string (used by the web app and tests)."""
    return parse_config(_toml(text, "config"))


def as_table(value: Any, where: str) -> dict:
    if not isinstance(value, dict):
        raise ConfigError(f"{where}={value!r}: must be a table {{...}}")
    return value


def harmonic_entries(harmonics, where: str) -> list:
    """Check a list of ``{order, ...}`` tables (WG profile harmonics) and return ``(where_k, table, order)``
    for each: the list must be a list, each entry a table with a positive integer ``order``."""
    if not isinstance(harmonics, list):
        raise ConfigError(f"{where}={harmonics!r}: must be a list of tables")
    out = []
    for k, h in enumerate(harmonics):
        hw = f"{where}[{k}]"
        h = as_table(h, hw)
        order = h.get("order")
        if not is_integer(order) or order < 1:
            raise ConfigError(f"{hw}.order={order!r}: must be a positive integer")
        out.append((hw, h, order))
    return out

