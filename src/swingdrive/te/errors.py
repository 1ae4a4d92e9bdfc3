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
identification from rig data. Eccentricities become their x/y components there. The vector, the
error types and their groups are defined once, in :mod:`swingdrive.te.layout` (:data:`ERROR_TYPES`,
:class:`~swingdrive.te.layout.ParameterLayout`); the fields of :class:`ErrorSet` follow its order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from swingdrive.exceptions import ConfigError
from swingdrive.te.layout import BLOCKS, ERROR_FIELDS, ERROR_KEYS, ERROR_TYPE, PAPER_ORDER, PROFILE_FIELD, layout_of

__all__ = ["ERROR_GROUPS", "ERROR_KEYS", "PAPER_ERROR_MM", "PAPER_PHASE_DEG", "ErrorSet", "WGProfileError",
           "paper_errors", "parameter_count", "parameter_groups", "parameter_names"]

# The paper's study conditions (Wei 2020, sect. 5): every error 0.006 mm, every phase pi/3.
PAPER_ERROR_MM = 0.006
PAPER_PHASE_DEG = 60.0


class _Counts(NamedTuple):
    """The sizes of an error set (a stand-in design for :func:`~swingdrive.te.layout.layout_of`, hashable)."""

    movable_teeth: int
    ring_teeth: int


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
        """True when the profile has no constant, no harmonic amplitude and no measured table."""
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
        """The error-free set of ``design`` (every error 0 mm; one entry per rod and per ring space)."""
        lay = layout_of(design)
        kw = {b.field: np.zeros(lay.shape(b)) for b in BLOCKS if b.field != PROFILE_FIELD}
        return cls(**{f: WGProfileError() if f == PROFILE_FIELD else (float(kw[f]) if kw[f].ndim == 0 else kw[f])
                      for f in ERROR_FIELDS})

    def scaled(self, factor: float) -> "ErrorSet":
        """Every error multiplied by ``factor`` (phases kept): for convergence studies."""
        wp = self.wg_profile
        wp = WGProfileError(
            wp.constant * factor,
            tuple((o, a * factor, p) for o, a, p in wp.harmonics),
            wp.table_angle,
            None if wp.table_value is None else wp.table_value * factor,
        )
        return ErrorSet(**{f: wp if f == PROFILE_FIELD else getattr(self, f) * factor for f in ERROR_FIELDS})

    def only(self, group: str) -> "ErrorSet":
        """This set with every error group but ``group`` set to zero (see :data:`ERROR_GROUPS`)."""
        if group not in ERROR_GROUPS:
            raise ConfigError(f"group={group!r}: unknown, choose one of {', '.join(ERROR_GROUPS)}")
        return replace(ErrorSet.zero_like(self), **{f: getattr(self, f) for f in ERROR_GROUPS[group]})

    @classmethod
    def zero_like(cls, other: "ErrorSet") -> "ErrorSet":
        """The error-free set with the rod and ring-space counts of ``other``."""
        return cls.zero(other._counts())

    @property
    def is_zero(self) -> bool:
        """True when every error of the set is zero."""
        return all(self.wg_profile.is_zero if f == PROFILE_FIELD else not np.any(getattr(self, f)) for f in ERROR_FIELDS)

    def _counts(self):
        """Stand-in design with this set's ``movable_teeth`` and ``ring_teeth`` (from its per-rod and
        per-space arrays), for :func:`~swingdrive.te.layout.layout_of`."""
        n = {}
        for b in BLOCKS:
            if b.size in ("rods", "spaces"):
                n.setdefault(b.size, int(np.shape(getattr(self, b.field))[0]))
        return _Counts(n.get("rods", 0), n.get("spaces", 0))

    # --- parameter vector ---------------------------------------------------------------
    def wg_orders(self) -> tuple[int, ...]:
        """The WG profile's harmonic orders (per WG revolution), sorted: the orders its parameter vector carries."""
        return tuple(sorted({int(o) for o, _, _ in self.wg_profile.harmonics}))

    def to_vector(self, wg_orders=None) -> np.ndarray:
        """Parameter vector in the order of :func:`parameter_names` (mm)."""
        if self.wg_profile.table_angle is not None:
            raise ConfigError("wg_profile: a measured table is not a finite parameter set; use constant/harmonics")
        orders = self.wg_orders() if wg_orders is None else tuple(wg_orders)
        lay = layout_of(self._counts(), orders)
        harm = {o: np.zeros(2) for o in lay.wg_orders}
        for o, a, p in self.wg_profile.harmonics:
            if int(o) not in harm:
                raise ConfigError(f"wg_profile: harmonic order {o} is not among the parameter orders {orders}")
            harm[int(o)] += a * np.array([math.cos(p), math.sin(p)])
        profile = {"one": self.wg_profile.constant, "wg_orders": np.array([harm[o] for o in lay.wg_orders]).reshape(-1, 2)}
        return lay.pack({b.name: profile[b.size] if b.field == PROFILE_FIELD else getattr(self, b.field) for b in BLOCKS})

    @classmethod
    def from_vector(cls, design, vec, wg_orders=()) -> "ErrorSet":
        """The set of ``design`` whose parameter vector (:meth:`to_vector`, [mm]) is ``vec``; ``wg_orders``
        are the WG harmonic orders the vector carries (cos/sin pairs)."""
        lay = layout_of(design, wg_orders)
        v = lay.unpack(vec)
        kw = {b.field: (float(v[b.name]) if v[b.name].ndim == 0 else v[b.name]) for b in BLOCKS if b.field != PROFILE_FIELD}
        profile = {b.size: v[b.name] for b in BLOCKS if b.field == PROFILE_FIELD}  # the constant, the cos/sin per order
        harmonics = tuple((o, math.hypot(c, s), math.atan2(s, c)) for o, (c, s) in zip(lay.wg_orders, profile["wg_orders"]))
        kw[PROFILE_FIELD] = WGProfileError(float(profile["one"]), harmonics)
        return cls(**kw)


# Error groups (the paper's six types, in the order of Wei 2020, Fig. 6a-f) -> ErrorSet fields.
ERROR_GROUPS = {key: ERROR_TYPE[key].fields for key in PAPER_ORDER}


def parameter_names(design, wg_orders=()) -> list[str]:
    """Name of every parameter of the vector (:class:`~swingdrive.te.layout.ParameterLayout`)."""
    return list(layout_of(design, wg_orders).names)


def parameter_count(design, wg_orders=()) -> int:
    """Length of the parameter vector."""
    return layout_of(design, wg_orders).count


def parameter_groups(design, wg_orders=()) -> list[str]:
    """The error group (one of :data:`ERROR_GROUPS`) of each parameter."""
    return list(layout_of(design, wg_orders).groups)


def paper_errors(design, group: str | None = None) -> ErrorSet:
    """The paper's study conditions (Wei 2020, sect. 5): 0.006 mm and pi/3 for every error.

    ``group`` picks one of the six error types (:data:`ERROR_GROUPS`); ``None`` gives all six
    together (the paper's "comprehensive error", Wei 2020, Fig. 6g). The ring profile error uses the
    0.006 mm for each of form, radial and pitch; the WG profile error is a constant normal
    deviation, the paper's reading of "the change in the normal direction".
    """
    e, ph = PAPER_ERROR_MM, math.radians(PAPER_PHASE_DEG)
    ecc = e * np.array([math.cos(ph), math.sin(ph)])
    lay = layout_of(design)  # every parameter e, every eccentricity (2-vector) e at phase ph; no WG harmonic
    full = ErrorSet.from_vector(design, lay.pack({b.name: np.broadcast_to(ecc if b.vector else e, lay.shape(b))
                                                  for b in BLOCKS}))
    return full if group is None else full.only(group)
