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

The ``[errors]`` TOML table (magnitudes in mm, phases in degrees) is parsed by
:mod:`swingdrive.config.errors`; this module holds the errors and never reads a table or a file.

All the errors enter the first-order models linearly, so an :class:`ErrorSet` maps to and from a
parameter vector (:meth:`ErrorSet.to_vector`), the basis of the fast tolerance analysis and the
identification from rig data. Eccentricities become their x/y components there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from swingdrive.exceptions import ConfigError

ERROR_KEYS = ("wg_eccentricity", "wg_profile", "rod_eccentricity", "rod_length", "ring_eccentricity", "ring_profile")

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


def paper_errors(design, group: str | None = None) -> ErrorSet:
    """The paper's study conditions (Wei 2020, sect. 5): 0.006 mm and pi/3 for every error.

    ``group`` picks one of the six error types (:data:`ERROR_GROUPS`); ``None`` gives all six
    together (the paper's "comprehensive error", Fig. 6g). The ring profile error uses the
    0.006 mm for each of form, radial and pitch; the WG profile error is a constant normal
    deviation, the paper's reading of "the change in the normal direction".
    """
    e, ph = PAPER_ERROR_MM, math.radians(PAPER_PHASE_DEG)
    ecc = e * np.array([math.cos(ph), math.sin(ph)])
    zb, zk = design.movable_teeth, design.ring_teeth
    full = ErrorSet(ecc, WGProfileError(constant=e), np.tile(ecc, (zb, 1)), np.full(zb, e), ecc.copy(), e,
                    np.full(zk, e), np.full(zk, e))
    return full if group is None else full.only(group)


