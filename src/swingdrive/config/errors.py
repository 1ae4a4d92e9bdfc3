"""The ``[errors]`` table: magnitudes in mm, phases in degrees, into a :class:`~swingdrive.te.errors.ErrorSet`.

The table's keys are the six errors of Wei 2020, sect. 3 (:data:`swingdrive.te.errors.ERROR_KEYS`;
the frames and signs are in :mod:`swingdrive.te.errors`). The phase of an eccentricity is the
direction of the offset vector in its frame. Every per-rod and per-space entry accepts one value
for all or a list of exactly ``movable_teeth`` / ``ring_teeth`` values. A measured WG profile is a
CSV file (body angle [deg], normal deviation [mm]) read here, so that :mod:`swingdrive.te` never
reads a file.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from swingdrive.exceptions import ConfigError, shown
from swingdrive.te.errors import ERROR_KEYS, PAPER_ERROR_MM, PAPER_PHASE_DEG, ErrorSet, WGProfileError
from swingdrive.validation import as_table, check_keys, harmonic_entries, require_number

ECC_KEYS = ("magnitude", "phase_deg")


# --- parsing the [errors] table ---------------------------------------------------------
def _eccentricity(value, where: str) -> np.ndarray:
    table = as_table(value, where)
    check_keys(table, ECC_KEYS, where)
    mag = require_number(table.get("magnitude", 0.0), f"{where}.magnitude", unit="mm", allow_negative=False)
    ph = math.radians(require_number(table.get("phase_deg", 0.0), f"{where}.phase_deg", unit="deg"))
    return np.array([mag * math.cos(ph), mag * math.sin(ph)])


def _per_item(value, count: int, where: str, parse):
    """One value for all items or a list of exactly ``count`` values."""
    if isinstance(value, list):
        if len(value) != count:
            raise ConfigError(f"{where}: a list of {len(value)} values, expected {count} (one per item) or a single value")
        return [parse(v, f"{where}[{k}]") for k, v in enumerate(value)]
    return [parse(value, where)] * count


def _number(v, where):
    return require_number(v, where, unit="mm")


def _wg_profile(value, where: str, base_dir: Path | None) -> WGProfileError:
    if not isinstance(value, dict):
        return WGProfileError(constant=_number(value, where))
    check_keys(value, ("constant", "harmonics", "table"), where)
    const = _number(value.get("constant", 0.0), f"{where}.constant")
    harmonics = []
    for hw, h, order in harmonic_entries(value.get("harmonics", []), f"{where}.harmonics"):
        check_keys(h, ("order", "amplitude", "phase_deg"), hw)
        amp = _number(h.get("amplitude", 0.0), f"{hw}.amplitude")
        ph = math.radians(require_number(h.get("phase_deg", 0.0), f"{hw}.phase_deg", unit="deg"))
        harmonics.append((order, amp, ph))
    ta = tv = None
    if "table" in value:
        ta, tv = read_profile_table(value["table"], f"{where}.table", base_dir)
    return WGProfileError(const, tuple(harmonics), ta, tv)


MAX_TABLE_BYTES = 64 * 2**20  # [bytes] a measured profile of 1e6 points is ~30 MB of CSV


MAX_TABLE_ROWS = 1_000_000  # points of a measured profile: far beyond any CMM scan of one part


def read_profile_table(path_text, where: str, base_dir: Path | None):
    """Measured WG profile: CSV with columns body angle [deg], normal deviation [mm] (header optional).

    A message names the file and a line number, never the file's content (the file may be anything
    a user typed by mistake).
    """
    if not isinstance(path_text, str) or not path_text.strip() or "\x00" in path_text:
        raise ConfigError(f"{where}={shown(path_text)}: must be a path to a CSV file")
    path = Path(path_text)
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    try:
        if not path.is_file():
            raise ConfigError(f"{where}={shown(path_text)}: {'no such file' if not path.exists() else 'not a regular file'}")
        if path.stat().st_size > MAX_TABLE_BYTES:
            raise ConfigError(f"{where}={shown(path_text)}: larger than the {MAX_TABLE_BYTES // 2**20} MiB a profile table may have")
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{where}={shown(path_text)}: cannot be read ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ConfigError(f"{where}={shown(path_text)}: not a CSV text file (not UTF-8 text)") from None
    rows, header_seen = [], False
    for n, line in enumerate(text.splitlines(), start=1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        cells = [c.strip() for c in line.split(",")]
        try:
            if len(cells) != 2:
                raise ValueError
            rows.append((float(cells[0]), float(cells[1])))
        except ValueError:
            if not rows and not header_seen:  # one header line before the numbers
                header_seen = True
                continue
            raise ConfigError(f"{where}={shown(path_text)}: line {n} is not two numbers 'angle_deg, deviation_mm' "
                              f"({len(cells)} fields)") from None
        if len(rows) > MAX_TABLE_ROWS:
            raise ConfigError(f"{where}={shown(path_text)}: more than {MAX_TABLE_ROWS} rows")
    data = np.array(rows, dtype=float).reshape(-1, 2)
    if data.shape[0] < 4:
        raise ConfigError(f"{where}={shown(path_text)}: expected at least 4 rows of 'angle_deg, deviation_mm'")
    if not np.all(np.isfinite(data)):
        raise ConfigError(f"{where}={shown(path_text)}: contains NaN or infinite values")
    ang = np.mod(np.radians(data[:, 0]), 2 * np.pi)
    order = np.argsort(ang)
    return ang[order], data[order, 1]


def errors_from_table(table: dict | None, design, base_dir: Path | None = None) -> ErrorSet:
    """Parse an ``[errors]`` table (mm, degrees) into an :class:`ErrorSet` for ``design``."""
    table = dict(table or {})
    check_keys(table, ERROR_KEYS, "[errors]")
    zb, zk = design.movable_teeth, design.ring_teeth
    out = ErrorSet.zero(design)
    kw = {}
    if "wg_eccentricity" in table:
        kw["wg_ecc"] = _eccentricity(table["wg_eccentricity"], "[errors].wg_eccentricity")
    if "wg_profile" in table:
        kw["wg_profile"] = _wg_profile(table["wg_profile"], "[errors].wg_profile", base_dir)
    if "rod_eccentricity" in table:
        kw["rod_ecc"] = np.array(_per_item(table["rod_eccentricity"], zb, "[errors].rod_eccentricity", _eccentricity))
    if "rod_length" in table:
        kw["rod_length"] = np.array(_per_item(table["rod_length"], zb, "[errors].rod_length", _number))
    if "ring_eccentricity" in table:
        kw["ring_ecc"] = _eccentricity(table["ring_eccentricity"], "[errors].ring_eccentricity")
    if "ring_profile" in table:
        rp = as_table(table["ring_profile"], "[errors].ring_profile")
        check_keys(rp, ("form", "radial", "pitch"), "[errors].ring_profile")
        if "form" in rp:
            kw["ring_form"] = _number(rp["form"], "[errors].ring_profile.form")
        if "radial" in rp:
            kw["ring_radial"] = np.array(_per_item(rp["radial"], zk, "[errors].ring_profile.radial", _number))
        if "pitch" in rp:
            kw["ring_pitch"] = np.array(_per_item(rp["pitch"], zk, "[errors].ring_profile.pitch", _number))
    return replace(out, **kw)


def paper_error_table() -> dict:
    """The paper's study conditions (Wei 2020, sect. 5) as an ``[errors]`` table [mm, deg].

    The one definition of the paper's error set: :func:`paper_errors` parses it, the web app
    fills its form with it.
    """
    e, p = PAPER_ERROR_MM, PAPER_PHASE_DEG
    return {
        "wg_eccentricity": {"magnitude": e, "phase_deg": p}, "wg_profile": e,
        "rod_eccentricity": {"magnitude": e, "phase_deg": p}, "rod_length": e,
        "ring_eccentricity": {"magnitude": e, "phase_deg": p},
        "ring_profile": {"form": e, "radial": e, "pitch": e},
    }

