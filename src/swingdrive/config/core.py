"""Configuration files (TOML): ``[design]``, ``[errors]``, ``[tolerances]``, ``[rig]``, ``[load]``, ``[report]``.

One file describes a drive and what is wrong with it. Every key is checked: an unknown or
misspelt key is an error that names it and lists the valid ones, never silently ignored. An empty
or absent ``[design]`` is the paper's drive (Wei 2020, sect. 5). The sections ``[errors]`` and
``[tolerances]`` and ``[load]`` are parsed by :mod:`swingdrive.config.errors`,
:mod:`swingdrive.config.tolerances` and :mod:`swingdrive.config.load` into the typed objects the
library takes (:class:`~swingdrive.te.errors.ErrorSet`, :class:`~swingdrive.analysis.tolerance.ToleranceSpec`,
:class:`~swingdrive.load.spec.LoadSpec`); ``[rig]`` and ``[report]`` by their own packages. This
module reads the file and dispatches.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from swingdrive.analysis.tolerance_spec import ToleranceSpec
from swingdrive.config.errors import errors_from_table
from swingdrive.config.load import load_spec_from_table
from swingdrive.config.rig import rig_from_options
from swingdrive.config.tolerances import tolerances_from_table
from swingdrive.design import Design
from swingdrive.exceptions import ConfigError, shown
from swingdrive.te.errors import ErrorSet
from swingdrive.validation import check_keys

SECTIONS = ("design", "errors", "tolerances", "rig", "load", "report")
MAX_CONFIG_BYTES = 10 * 2**20  # [bytes] a config is a few kB; a larger file is a data file given by mistake
MAX_NESTING = 32  # deepest array/table nesting read; the deepest real config nests ~3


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
    load_table: dict = field(default_factory=dict)  # the [load] table as written (``load`` is it parsed)

    @property
    def base_dir(self) -> Path | None:
        """The folder relative paths in the file (a measured profile table) are read from."""
        return self.path.parent if self.path else None

    def error_set(self, design: Design | None = None) -> ErrorSet:
        """The ``[errors]`` table as an :class:`ErrorSet` of ``design`` (default: this config's drive) [mm, rad]."""
        return errors_from_table(self.errors, design or self.design, base_dir=self.base_dir)

    def tolerance_spec(self, design: Design | None = None) -> ToleranceSpec:
        """The ``[tolerances]`` table as a :class:`ToleranceSpec` of ``design`` (default: this config's drive) [mm]."""
        return tolerances_from_table(self.tolerances, design or self.design)


def parse_config(data: dict, path: Path | None = None) -> Config:
    """A :class:`Config` from an already-read TOML document ``data``; ``path`` names it in messages.

    Unknown sections are a :class:`ConfigError`; ``[design]`` and ``[load]`` are validated here,
    the other tables are kept as given (``{}`` if absent).
    """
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
        load_table=dict(data.get("load", {})),
    )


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
    data = read_toml_file(path, "config")
    return validate_config(parse_config(data, path))


def read_toml_file(path: str | Path, name: str = "config") -> dict:
    """Read and parse the TOML file ``path`` that a user gave as ``name`` (a config, a requirement).

    Every failure is one :class:`ConfigError` ``name=path: reason``: a folder, a missing or
    non-regular file (a device, pipe or socket), a file over :data:`MAX_CONFIG_BYTES` (a data file
    given by mistake), one that cannot be read, is not UTF-8 text, is not valid TOML or nests deeper
    than :data:`MAX_NESTING`.
    """
    path = Path(path)
    where = f"{name}={shown(str(path))}"
    try:
        if path.is_dir():
            raise ConfigError(f"{where}: is a directory, expected a TOML file")
        if not path.exists():
            raise ConfigError(f"{where}: no such file")
        if not path.is_file():
            raise ConfigError(f"{where}: not a regular file (a device, pipe or socket); give a TOML file")
        if path.stat().st_size > MAX_CONFIG_BYTES:
            raise ConfigError(f"{where}: {path.stat().st_size} bytes, larger than the "
                              f"{MAX_CONFIG_BYTES // 2**20} MiB a {name} may have (a data file given as the {name}?)")
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{where}: cannot be read ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{name}={str(path)!r}: not a TOML text file (it is not UTF-8 text; binary data?)") from None
    return _toml(text, where)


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
    """Parse every section of ``cfg`` once, so that any bad key or value raises :class:`ConfigError` now."""
    if cfg.errors:
        cfg.error_set()
    if cfg.tolerances:
        cfg.tolerance_spec()
    if cfg.rig:
        rig_from_options(cfg.rig)
    if cfg.report:  # the report package is imported only for a [report] table (it loads Matplotlib)
        from swingdrive.report.meta import report_meta_from_table

        report_meta_from_table(cfg.report)
    return cfg


def loads_config(text: str) -> Config:
    """Parse a TOML string (used by the web app and tests)."""
    return parse_config(_toml(text, "config"))


