"""The title block and the stated requirements of a report: the ``[report]`` config table.

```toml
[report]
project = "Joint 3 reducer"     # title block
part = "SRD-12 ratio 6"
revision = "B"
author = "A. Engineer"
date = "2026-12-15"             # default: today
te_peak_to_peak_limit_arcsec = 150   # requirement: combined TE peak-to-peak [arcsec]
yield_percent = 95              # requirement: share of toleranced drives within that limit [%]
```

Every key is optional; the command line (``swingdrive report --project ...``) overrides the file.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, replace

from swingdrive.exceptions import ConfigError
from swingdrive.validation import check_keys, require_number

TEXT_KEYS = ("project", "part", "revision", "author", "date")
NUMBER_KEYS = ("te_peak_to_peak_limit_arcsec", "yield_percent")
MAX_TEXT = 120  # characters of a title-block field: one line of the A4 title block


@dataclass(frozen=True)
class ReportMeta:
    """Title block and requirements of a report (see the module docstring)."""

    project: str = "swingdrive analysis"
    part: str = ""
    revision: str = "-"
    author: str = ""
    date: str = ""
    te_peak_to_peak_limit_arcsec: float | None = None
    yield_percent: float | None = None

    def with_date(self) -> ReportMeta:
        return self if self.date else replace(self, date=_dt.date.today().isoformat())

    def override(self, **kw) -> ReportMeta:
        """A copy with every given, non-``None`` field replaced (command-line options over the file)."""
        given = {k: v for k, v in kw.items() if v is not None}
        for k, v in given.items():
            if k in TEXT_KEYS:
                _check_text(v, f"--{k}")
        return replace(self, **given)


def _check_text(value, where: str) -> str:
    if not isinstance(value, str):
        raise ConfigError(f"{where}={value!r}: must be a text string")
    if len(value) > MAX_TEXT or "\n" in value:
        raise ConfigError(f"{where}={value[:40]!r}...: must be one line of at most {MAX_TEXT} characters")
    return value


def report_meta_from_table(table: dict | None) -> ReportMeta:
    """A :class:`ReportMeta` from the ``[report]`` table, every key checked."""
    table = dict(table or {})
    check_keys(table, TEXT_KEYS + NUMBER_KEYS, "[report]")
    kw = {}
    for k in TEXT_KEYS:
        if k in table:
            value = table[k]
            if k == "date" and isinstance(value, (_dt.date, _dt.datetime)):
                value = value.isoformat()[:10]
            kw[k] = _check_text(value, f"[report].{k}")
    if "te_peak_to_peak_limit_arcsec" in table:
        v = require_number(table["te_peak_to_peak_limit_arcsec"], "[report].te_peak_to_peak_limit_arcsec", unit="arcsec")
        if v <= 0:
            raise ConfigError(f"[report].te_peak_to_peak_limit_arcsec={v:g} arcsec: must be positive")
        kw["te_peak_to_peak_limit_arcsec"] = v
    if "yield_percent" in table:
        v = require_number(table["yield_percent"], "[report].yield_percent", unit="%")
        if not 0 < v < 100:
            raise ConfigError(f"[report].yield_percent={v:g}: must lie strictly between 0 and 100 %")
        kw["yield_percent"] = v
    return ReportMeta(**kw)
