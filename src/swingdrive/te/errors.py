"""The six component errors of Wei 2020, sect. 3, as one validated set (MODEL.md sect. 5).

| error                                  | field            | frame and meaning                                                    |
|----------------------------------------|------------------|----------------------------------------------------------------------|
| WG eccentricity (Wei 2020, eq. (2))    | ``wg_ecc``       | profile centre offset [mm], WG body frame (turns with the WG)        |
| WG profile error                       | ``wg_profile``   | normal deviation ``w_H(psi)`` [mm] at WG body angle ``psi``,         |
|                                        |                  | positive = material added                                            |
| swing-rod eccentricity                 | ``rod_ecc``      | pivot ``j`` offset [mm], fixed (separator) frame (Wei 2020, eq. (5)) |
| swing-rod length (Wei 2020, eq. (7))   | ``rod_length``   | rod ``j`` longer by ``dl_j`` [mm]                                    |
| ring eccentricity (Wei 2020, eq. (17)) | ``ring_ecc``     | profile centre offset [mm], ring body frame                          |
| ring profile (Wei 2020, eqs (13)-(15)) | ``ring_form``,   | form error ``e_delta`` [mm] (normal, all spaces), radial error       |
|                                        | ``ring_radial``, | ``R_k`` [mm] (space ``k`` moved radially inward) and cumulative      |
|                                        | ``ring_pitch``   | pitch error ``P_k`` [mm] (arc on the pitch circle, space ``k``       |
|                                        |                  | turned against the rotation), all positive = material added on       |
|                                        |                  | the contacting flank                                                 |

The ``[errors]`` TOML table takes magnitudes in mm and phases in degrees; the phase of an
eccentricity is the direction of the offset vector in its frame. Every per-rod and per-space entry
accepts one value for all or a list of exactly ``movable_teeth`` / ``ring_teeth`` values.

All the errors enter the first-order models linearly, so an :class:`ErrorSet` maps to and from a
parameter vector (:meth:`ErrorSet.to_vector`), the basis of the fast tolerance analysis and the
identification from rig data. Eccentricities become their x/y components there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from swingdrive.config import as_table, check_keys, harmonic_entries, require_number
from swingdrive.exceptions import ConfigError, shown

ERROR_KEYS = ("wg_eccentricity", "wg_profile", "rod_eccentricity", "rod_length", "ring_eccentricity", "ring_profile")
ECC_KEYS = ("magnitude", "phase_deg")

# The paper's study conditions (Wei 2020, sect. 5): every error 0.006 mm, every phase pi/3.
PAPER_ERROR_MM = 0.006
PAPER_PHASE_DEG = 60.0


@dataclass(frozen=True)
class WGProfileError:
    """Normal deviation of the WG profile ``w_H(psi)`` [mm], positive = material added.

    ``w(psi) = constant + sum_n a_n cos(n psi - p_n)`` plus, optionally, a measured table
    (body angle [rad], deviation [mm]) interpolated periodically.
    """

    constant: float = 0.0
    harmonics: tuple = ()  # tuples (order, amplitude [mm], phase [rad])
    table_angle: np.ndarray | None = None
    table_value: np.ndarray | None = None

    def __call__(self, psi):
        psi = np.asarray(psi, dtype=float)
        out = np.full(psi.shape, self.constant)
        for order, amp, phase in self.harmonics:
            out = out + amp * np.cos(order * psi - phase)
        if self.table_angle is not None:
            out = out + np.interp(np.mod(psi, 2 * np.pi), self.table_angle, self.table_value, period=2 * np.pi)
        return out

    @property
    def is_zero(self) -> bool:
        return self.constant == 0.0 and all(a == 0.0 for _, a, _ in self.harmonics) and self.table_angle is None


@dataclass(frozen=True)
class ErrorSet:
    """One drive's component errors (MODEL.md sect. 5). Lengths in mm, angles in rad."""

    wg_ecc: np.ndarray
    wg_profile: WGProfileError
    rod_ecc: np.ndarray  # (Zb, 2)
    rod_length: np.ndarray  # (Zb,)
    ring_ecc: np.ndarray  # (2,)
    ring_form: float
    ring_radial: np.ndarray  # (Zk,)
    ring_pitch: np.ndarray  # (Zk,)

    @classmethod
    def zero(cls, design) -> "ErrorSet":
        zb, zk = design.movable_teeth, design.ring_teeth
        return cls(np.zeros(2), WGProfileError(), np.zeros((zb, 2)), np.zeros(zb), np.zeros(2), 0.0, np.zeros(zk), np.zeros(zk))

    def scaled(self, factor: float) -> "ErrorSet":
        """Every error multiplied by ``factor`` (phases kept): for convergence studies."""
        wp = self.wg_profile
        wp = WGProfileError(
            wp.constant * factor,
            tuple((o, a * factor, p) for o, a, p in wp.harmonics),
            wp.table_angle,
            None if wp.table_value is None else wp.table_value * factor,
        )
        return ErrorSet(
            self.wg_ecc * factor, wp, self.rod_ecc * factor, self.rod_length * factor, self.ring_ecc * factor,
            self.ring_form * factor, self.ring_radial * factor, self.ring_pitch * factor,
        )

    def only(self, group: str) -> "ErrorSet":
        """This set with every error group but ``group`` set to zero (see :data:`ERROR_GROUPS`)."""
        if group not in ERROR_GROUPS:
            raise ConfigError(f"group={group!r}: unknown, choose one of {', '.join(ERROR_GROUPS)}")
        return replace(ErrorSet.zero_like(self), **{f: getattr(self, f) for f in ERROR_GROUPS[group]})

    @classmethod
    def zero_like(cls, other: "ErrorSet") -> "ErrorSet":
        return cls(
            np.zeros(2), WGProfileError(), np.zeros_like(other.rod_ecc), np.zeros_like(other.rod_length),
            np.zeros(2), 0.0, np.zeros_like(other.ring_radial), np.zeros_like(other.ring_pitch),
        )

    # --- parameter vector ---------------------------------------------------------------
    def wg_orders(self) -> tuple[int, ...]:
        return tuple(sorted({int(o) for o, _, _ in self.wg_profile.harmonics}))

    def to_vector(self, wg_orders=None) -> np.ndarray:
        """Parameter vector in the order of :func:`parameter_names` (mm)."""
        if self.wg_profile.table_angle is not None:
            raise ConfigError("wg_profile: a measured table is not a finite parameter set; use constant/harmonics")
        orders = self.wg_orders() if wg_orders is None else tuple(wg_orders)
        harm = {o: np.zeros(2) for o in orders}
        for o, a, p in self.wg_profile.harmonics:
            if int(o) not in harm:
                raise ConfigError(f"wg_profile: harmonic order {o} is not among the parameter orders {orders}")
            harm[int(o)] += a * np.array([math.cos(p), math.sin(p)])
        parts = [self.wg_ecc, [self.wg_profile.constant]]
        parts += [harm[o] for o in orders]
        parts += [self.rod_ecc[:, 0], self.rod_ecc[:, 1], self.rod_length, self.ring_ecc, [self.ring_form],
                  self.ring_radial, self.ring_pitch]
        return np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts])

    @classmethod
    def from_vector(cls, design, vec, wg_orders=()) -> "ErrorSet":
        vec = np.asarray(vec, dtype=float)
        zb, zk = design.movable_teeth, design.ring_teeth
        n = parameter_count(design, wg_orders)
        if vec.shape != (n,):
            raise ConfigError(f"parameter vector has shape {vec.shape}, expected ({n},)")
        k = 0

        def take(m):
            nonlocal k
            out = vec[k : k + m]
            k += m
            return out

        wg_ecc = take(2).copy()
        const = float(take(1)[0])
        harmonics = []
        for o in wg_orders:
            c, s = take(2)
            harmonics.append((int(o), math.hypot(c, s), math.atan2(s, c)))
        rx, ry, dl = take(zb), take(zb), take(zb)
        ring_ecc = take(2).copy()
        form = float(take(1)[0])
        radial, pitch = take(zk).copy(), take(zk).copy()
        return cls(wg_ecc, WGProfileError(const, tuple(harmonics)), np.stack([rx, ry], -1), dl.copy(), ring_ecc, form, radial, pitch)


# Error groups (the paper's six types) -> ErrorSet fields.
ERROR_GROUPS = {
    "wg_profile": ("wg_profile",),
    "wg_eccentricity": ("wg_ecc",),
    "rod_eccentricity": ("rod_ecc",),
    "rod_length": ("rod_length",),
    "ring_eccentricity": ("ring_ecc",),
    "ring_profile": ("ring_form", "ring_radial", "ring_pitch"),
}


def parameter_names(design, wg_orders=()) -> list[str]:
    zb, zk = design.movable_teeth, design.ring_teeth
    names = ["wg_ecc_x", "wg_ecc_y", "wg_profile_const"]
    for o in wg_orders:
        names += [f"wg_profile_cos[{o}]", f"wg_profile_sin[{o}]"]
    names += [f"rod_ecc_x[{j}]" for j in range(zb)] + [f"rod_ecc_y[{j}]" for j in range(zb)]
    names += [f"rod_length[{j}]" for j in range(zb)]
    names += ["ring_ecc_x", "ring_ecc_y", "ring_form"]
    names += [f"ring_radial[{k}]" for k in range(zk)] + [f"ring_pitch[{k}]" for k in range(zk)]
    return names


def parameter_count(design, wg_orders=()) -> int:
    return 6 + 2 * len(tuple(wg_orders)) + 3 * design.movable_teeth + 2 * design.ring_teeth


def parameter_groups(design, wg_orders=()) -> list[str]:
    """The error group (one of :data:`ERROR_GROUPS`) of each parameter."""
    out = []
    for name in parameter_names(design, wg_orders):
        base = name.split("[")[0]
        out.append({
            "wg_ecc_x": "wg_eccentricity", "wg_ecc_y": "wg_eccentricity", "wg_profile_const": "wg_profile",
            "wg_profile_cos": "wg_profile", "wg_profile_sin": "wg_profile", "rod_ecc_x": "rod_eccentricity",
            "rod_ecc_y": "rod_eccentricity", "rod_length": "rod_length", "ring_ecc_x": "ring_eccentricity",
            "ring_ecc_y": "ring_eccentricity", "ring_form": "ring_profile", "ring_radial": "ring_profile",
            "ring_pitch": "ring_profile",
        }[base])
    return out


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


def paper_errors(design, group: str | None = None) -> ErrorSet:
    """The paper's study conditions (Wei 2020, sect. 5): 0.006 mm and pi/3 for every error.

    ``group`` picks one of the six error types (:data:`ERROR_GROUPS`); ``None`` gives all six
    together (the paper's "comprehensive error", Fig. 6g). The ring profile error uses the
    0.006 mm for each of form, radial and pitch; the WG profile error is a constant normal
    deviation, the paper's reading of "the change in the normal direction".
    """
    full = errors_from_table(paper_error_table(), design)
    return full if group is None else full.only(group)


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
