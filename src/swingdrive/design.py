"""A validated drive design: the dimensions of Wei 2020, sects 2 and 5, and the rules they must meet.

A :class:`Design` is the one place where the dimensions live. Creating one checks every rule
that a buildable drive must satisfy and raises :class:`~swingdrive.exceptions.DesignError`
naming the parameter, its value and the rule. Undercut of a profile is not an error here: it is
reported by :func:`swingdrive.geometry.profile_checks` (a field and a warning), and becomes an
error only when the user asks for ``--strict``. The clearance rules (rollers and rods clear each
other and the wave generator over the cycle) are checked here too (:func:`check_clearances`) on the
clearances :mod:`swingdrive.geometry` computes; geometry never imports this module. The design rules (coverage, pressure angles,
undercut margins) as pass / warn / fail checks are in :mod:`swingdrive.checks`.

Tooth counts (MODEL.md sect. 1): ``Zb = Zk - Zh`` movable teeth with the ring turning the same way
as the wave generator (default), or ``Zb = Zk + Zh`` with the ring turning the other way
(``ring_rotation = "opposite"``); the ratio magnitude is ``i = Zk / Zh`` either way.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, fields

import numpy as np

from swingdrive.exceptions import DesignError, shown
from swingdrive.geometry import clearances
from swingdrive.motion import MOTION_LAWS
from swingdrive.validation import is_integer, is_real

RING_ROTATIONS = ("same", "opposite")


MAX_TEETH = 1000  # largest tooth count: the models' work grows with teeth x grid points; real drives have < 200


def _require_int(name, value, minimum, rule):
    """An integer tooth count in ``[minimum, MAX_TEETH]`` (an integral float such as ``12.0`` is accepted)."""
    if not is_real(value):
        raise DesignError(f"{name}={shown(value)}: must be an integer tooth count")
    if not is_integer(value):
        if not (math.isfinite(float(value)) and float(value).is_integer()):
            raise DesignError(f"{name}={value!r}: must be an integer tooth count")
    if value > MAX_TEETH:
        raise DesignError(f"{name}={value if isinstance(value, numbers.Integral) else format(value, 'g')}: at most {MAX_TEETH} teeth (a bound that keeps the models' memory and "
                          f"time finite; real movable teeth drives have fewer than 200)")
    value = int(value)
    if value < minimum:
        raise DesignError(f"{name}={value}: {rule}")
    return value


def _require_positive(name, value, unit):
    if not is_real(value):
        raise DesignError(f"{name}={value!r}: must be a number [{unit}]")
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise DesignError(f"{name}={value:g} {unit}: must be a positive finite number")
    return value


def _culprits(design, names, rule_holds) -> list:
    """``names`` ordered so that those whose paper value alone would satisfy the rule come first.

    A rule (the roller fits, rollers clear each other) involves several parameters; the message
    names all of them, the one the user most likely changed first (the web page marks that field).
    """
    first = []
    for name in names:
        trial = dict(design.__dict__)
        trial[name] = getattr(PAPER_DEFAULTS, name)
        try:
            ok = bool(rule_holds(_Trial(trial)))
        except (ArithmeticError, ValueError):
            ok = False
        if ok:
            first.append(name)
    return first + [n for n in names if n not in first]


class _Trial:
    def __init__(self, values):
        self.__dict__.update(values)

    def __getattr__(self, name):  # derived quantities a rule needs
        if name == "movable_teeth":
            return self.ring_teeth - (1 if self.ring_rotation == "same" else -1) * self.waves
        raise AttributeError(name)


def _named(design, names, unit) -> str:
    """``base_radius=1e+06 mm, roller_radius=6 mm, ...``: every parameter a rule involves, with its value."""
    def one(n):
        v = getattr(design, n)
        return f"{n}={v:g}{' ' + unit if unit and not isinstance(v, int) else ''}"

    return ", ".join(one(n) for n in names)


def check_clearances(design, samples: int = 720) -> None:
    """Raise :class:`DesignError` if neighbouring rollers or rods collide, or a rod cuts the WG.

    The clearances are those of :func:`swingdrive.geometry.clearances` over one WG revolution in
    ``samples`` steps [-]; each must be positive [mm]. The message names the parameters the rule
    involves, the one the user most likely changed first (:func:`_culprits`).
    """
    c = clearances(design, samples)
    r = design.roller_radius
    rc, zh, zb = design.distribution_radius, design.waves, design.movable_teeth
    if c.roller_gap_mm <= 0.0:
        names = _culprits(design, ("ring_teeth", "waves", "distribution_radius", "roller_radius"),
                          lambda d: 2.0 * d.distribution_radius * math.sin(math.pi / max(d.movable_teeth, 1))
                          > 2.0 * d.roller_radius)  # order only: pivot spacing against a roller diameter
        raise DesignError(
            f"{_named(design, names, 'mm')}: neighbouring rollers collide, their centres come within "
            f"{c.roller_gap_mm + 2.0 * r:.3f} mm < 2 roller_radius = {2 * r:g} mm (fewer movable_teeth = ring_teeth - waves "
            f"= {zb}, a larger distribution_radius or a smaller roller_radius)"
        )
    if c.roller_rod_mm <= 0.0:
        raise DesignError(
            f"roller_radius={r:g} mm, ring_teeth={design.ring_teeth}, waves={zh}, distribution_radius={rc:g} mm: "
            f"a roller hits the neighbouring swing rod, clearance {c.roller_rod_mm:.3f} mm <= 0 (fewer movable_teeth "
            f"= {zb}, a larger distribution_radius or a smaller roller_radius)"
        )
    if c.rods_cross:
        raise DesignError(
            f"rod_length={design.rod_length:g} mm: neighbouring swing rods cross during the cycle "
            f"(fewer movable_teeth, a shorter rod or a smaller swing_coefficient)"
        )
    if c.rod_wg_mm <= 0.0:
        raise DesignError(
            f"rod_length={design.rod_length:g} mm: the swing rod cuts into the wave generator "
            f"(penetration {-c.rod_wg_mm:.3f} mm); lengthen rod_length or reduce base_radius"
        )



@dataclass(frozen=True)
class Design:
    """Dimensions of a swing-rod movable teeth drive (defaults: the paper's example, Wei 2020, sect. 5).

    Parameters
    ----------
    ring_teeth : int
        ``Zk``, teeth of the ring gear (output) [-].
    waves : int
        ``Zh``, lobes of the wave generator (input cam); 2 = "double generating wave" [-].
    distribution_radius : float
        ``rc``, radius of the circle of swing-rod pivots ``O2_j`` [mm].
    rod_length : float
        ``l``, swing-rod length from pivot ``O2`` to roller pin ``O1`` [mm].
    base_radius : float
        ``r0``, base-circle radius of the wave generator [mm].
    roller_radius : float
        ``r``, radius of the movable tooth (roller) [mm].
    swing_coefficient : float
        ``A``, semi-amplitude of the swing [rad] (MODEL.md sect. 3).
    motion_law : str
        ``harmonic`` (default), ``cycloidal`` or ``quintic``.
    ring_rotation : str
        ``same`` (``Zb = Zk - Zh``, default) or ``opposite`` (``Zb = Zk + Zh``).
    """

    ring_teeth: int = 12
    waves: int = 2
    distribution_radius: float = 48.0
    rod_length: float = 12.0
    base_radius: float = 40.0
    roller_radius: float = 6.0
    swing_coefficient: float = 0.18
    motion_law: str = "harmonic"
    ring_rotation: str = "same"

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        set_("waves", _require_int("waves", self.waves, 1, "a wave generator needs at least 1 lobe"))
        set_("ring_teeth", _require_int("ring_teeth", self.ring_teeth, 1, "must be at least 1"))
        if self.ring_teeth <= self.waves:
            raise DesignError(
                f"ring_teeth={self.ring_teeth}: must exceed waves={self.waves} "
                f"(a reducer with ratio ring_teeth / waves > 1; with ring_rotation='same', "
                f"movable_teeth = ring_teeth - waves must be at least 1)"
            )
        for name, unit in (
            ("distribution_radius", "mm"),
            ("rod_length", "mm"),
            ("base_radius", "mm"),
            ("roller_radius", "mm"),
            ("swing_coefficient", "rad"),
        ):
            set_(name, _require_positive(name, getattr(self, name), unit))
        if self.motion_law not in MOTION_LAWS:
            raise DesignError(f"motion_law={self.motion_law!r}: unknown, choose one of {', '.join(MOTION_LAWS)}")
        if self.ring_rotation not in RING_ROTATIONS:
            raise DesignError(f"ring_rotation={self.ring_rotation!r}: choose one of {', '.join(RING_ROTATIONS)}")
        rc, l, r0, r = self.distribution_radius, self.rod_length, self.base_radius, self.roller_radius
        lo, hi = abs(rc - l), rc + l
        if not lo < r0 + r < hi:
            names = _culprits(self, ("base_radius", "roller_radius", "distribution_radius", "rod_length"),
                              lambda d: abs(d.distribution_radius - d.rod_length) < d.base_radius + d.roller_radius
                              < d.distribution_radius + d.rod_length)
            raise DesignError(
                f"{_named(self, names, 'mm')}: the roller would not fit, r0 + r = {r0 + r:g} mm "
                f"must lie in (|rc - l|, rc + l) = ({lo:g}, {hi:g}) mm (rc = distribution_radius, l = rod_length)"
            )
        beta_max = self.beta0 + 2.0 * self.swing_coefficient
        if beta_max >= math.pi:
            raise DesignError(
                f"swing_coefficient={self.swing_coefficient:g} rad: the swing must stay below pi, "
                f"beta0 + 2A = {math.degrees(beta_max):.2f} deg >= 180 deg"
            )
        # Geometric rules over the whole cycle (collisions, rods clear the WG).
        check_clearances(self)

    # --- derived quantities -------------------------------------------------------------
    @property
    def direction(self) -> int:
        """``s`` = +1 if the ring turns the same way as the wave generator, -1 if opposite."""
        return 1 if self.ring_rotation == "same" else -1

    @property
    def movable_teeth(self) -> int:
        """``Zb``: number of swing rods and rollers [-]."""
        return self.ring_teeth - self.direction * self.waves

    @property
    def ratio(self) -> float:
        """``i = Zk / Zh``: reduction ratio magnitude, input turns per output turn [-]."""
        return self.ring_teeth / self.waves

    @property
    def signed_ratio(self) -> float:
        """``s * i``: WG angle over ring angle including the sense of rotation [-]."""
        return self.direction * self.ratio

    @property
    def beta0(self) -> float:
        """Base swing angle ``beta0`` [rad]: the roller touches the WG base circle, |OO1| = r0 + r."""
        rc, l, rb = self.distribution_radius, self.rod_length, self.base_radius + self.roller_radius
        return math.acos((rc**2 + l**2 - rb**2) / (2.0 * rc * l))

    @property
    def pivot_angles(self) -> np.ndarray:
        """``alpha_j = 2 pi j / Zb`` [rad] of the pivots ``O2_j`` in the fixed frame."""
        return 2.0 * np.pi * np.arange(self.movable_teeth) / self.movable_teeth

    @property
    def pitch_radius(self) -> float:
        """Reference radius for ring pitch errors [mm]: |OO1| at mid-swing ``beta0 + A``.

        A cumulative pitch error ``P_k`` [mm] is an arc on this circle (Wei 2020, eq. (14)).
        """
        rc, l = self.distribution_radius, self.rod_length
        b = self.beta0 + self.swing_coefficient
        return math.sqrt(rc**2 + l**2 - 2.0 * rc * l * math.cos(b))

    def plot(self, wg_angle_deg: float = 0.0, ax=None):
        """Draw the assembled drive at WG angle ``wg_angle_deg`` [deg]; returns the Figure.

        See :func:`swingdrive.plot.drawing.plot_drive` (rollers, rods, both profiles, contact normals).
        """
        from swingdrive.plot.drawing import plot_drive

        return plot_drive(self, math.radians(wg_angle_deg), ax)

    def to_dict(self) -> dict:
        """The dimensions as plain values (the ``[design]`` table of a config: mm, rad, counts)."""
        return asdict(self)

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """Names of the design fields, in declaration order (the keys of a config's ``[design]`` table)."""
        return tuple(f.name for f in fields(cls))


class _PaperDefaults:
    """The paper's values (Wei 2020, sect. 5), read off the dataclass defaults without validating."""

    def __getattr__(self, name):
        import dataclasses

        for f in dataclasses.fields(Design):
            if f.name == name:
                return f.default
        raise AttributeError(name)


PAPER_DEFAULTS = _PaperDefaults()


PAPER_DESIGN = Design()  # the paper's example drive (Wei 2020, sect. 5), built once and validated
