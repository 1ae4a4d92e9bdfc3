"""Objectives and constraints of the design search: what a candidate drive is worth, and whether it is allowed.

Each objective is a number a designer would put in a comparison table, with its sense (``min`` or
``max``) and unit. The registry :data:`OBJECTIVES` maps a name to an :class:`Objective`;
:func:`evaluate` computes any of them for one candidate, together with the constraint margins of
the requirement, from the same cached intermediate results.

Objectives
----------
``outer_diameter`` [mm, min]
    ``2 (R_ring + w)``: ``R_ring`` the largest radius of the ring's actual profile (the bottom of
    its deepest tooth space, sampled as in ``swingdrive design``: ``ring_profile_radius_max_mm``),
    ``w`` the requirement's ``ring_wall``. The pivots, rods and WG all lie inside ``R_ring``.
``undercut_margin`` [mm, max]
    The smaller of the ring and WG undercut margins (pitch-curve radius of curvature minus roller
    radius, :func:`swingdrive.geometry.profile_checks`).
``min_transmission_angle`` [deg, max]
    :func:`swingdrive.explore.rules.min_transmission_angle`: at the worst WG angle, the best
    driving tooth's transmission angle at the weaker of its two contacts.
``te_p99`` [arcsec, min]
    The ``yield`` percentile (default 99 %) of the peak-to-peak TE over one ring revolution of
    drives built to the ``[tolerances]``: first-order (``linear``, ``loaded`` combine) Monte Carlo
    of :func:`swingdrive.analysis.tolerance.monte_carlo` with ``te_samples`` assemblies and the
    requirement's ``seed``, so that it is a deterministic function of the design.
``torque_capacity`` [N·m, max], ``rigidity`` [N·m/arcmin, max], ``lost_motion_p99`` [arcmin, min]
    From the loaded drive (:mod:`swingdrive.load`, MODEL.md sect. 9): the largest torque whose
    maximum Hertz pressure stays within ``allowable_pressure``; the torsional rigidity (secant 50-100 %
    of the rated torque); the ``yield`` percentile of lost motion (at +-3 % of the rated torque) over
    ``lost_motion_samples`` seeded assemblies built to the tolerances.

Constraints (margins, positive = met) are every rule of ``Design`` validation and the designer's
rules of :mod:`swingdrive.explore.rules`, and from the requirement: ``outer_diameter`` (max minus
value [mm]), ``undercut`` [mm], ``transmission_angle`` [deg], ``te_budget`` [arcsec],
``lost_motion_budget`` [arcmin] and ``torque`` (capacity minus rated torque [N·m]) when given or
available.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from swingdrive.constants import ARCSEC_PER_RAD  # noqa: E402
from swingdrive.design import Design
from swingdrive.exceptions import ConfigError, DesignError
from swingdrive.explore import rules

PROFILE_SAMPLES = 2048  # as kinematics.design_summary, so outer_diameter re-evaluates through `swingdrive design`


@dataclass(frozen=True)
class Objective:
    """A registered objective of the design search: its name, sense, unit and description.

    Attributes
    ----------
    name : str
        Key in :data:`OBJECTIVES` and in ``Evaluation.objectives``.
    sense : {"min", "max"}
        Whether the search minimises or maximises it.
    unit : str
        Unit of its value (``"mm"``, ``"deg"``, ``"arcsec"``, ``"N·m"``, ``"N·m/arcmin"``, ``"arcmin"``).
    description : str
        One line for tables and help texts.
    needs_load : bool
        It is computed from the loaded drive (:mod:`swingdrive.load`).
    monte_carlo : bool
        It is a percentile over seeded toleranced assemblies.
    """

    name: str
    sense: str  # "min" | "max"
    unit: str
    description: str
    needs_load: bool = False
    monte_carlo: bool = False


OBJECTIVES = {o.name: o for o in (
    Objective("outer_diameter", "min", "mm", "ring outside diameter: 2 (ring profile max radius + ring_wall)"),
    Objective("undercut_margin", "max", "mm", "smaller of the ring and WG undercut margins"),
    Objective("min_transmission_angle", "max", "deg", "worst-case transmission angle of the best driving tooth"),
    Objective("te_p99", "min", "arcsec", "TE peak-to-peak at the yield percentile of toleranced drives", monte_carlo=True),
    Objective("torque_capacity", "max", "N·m", "largest torque within the allowable Hertz pressure", needs_load=True),
    Objective("rigidity", "max", "N·m/arcmin", "torsional rigidity, secant 50-100 % of the rated torque", needs_load=True),
    Objective("lost_motion_p99", "min", "arcmin", "lost motion (+-3 % rated torque) at the yield percentile of "
              "toleranced drives", needs_load=True, monte_carlo=True),
)}
KINEMATIC_DEFAULT = ("outer_diameter", "min_transmission_angle", "undercut_margin")
LOADED_DEFAULT = ("outer_diameter", "torque_capacity", "lost_motion_p99")


def default_objectives() -> tuple:
    """Outer diameter, torque capacity, lost motion (the loaded drive, :mod:`swingdrive.load`)."""
    return LOADED_DEFAULT


def uses_load(requirement, objectives) -> bool:
    """The loaded drive is evaluated: a load objective is asked for, or a lost-motion budget given."""
    return (any(OBJECTIVES[n].needs_load for n in objectives)
            or requirement.lost_motion_budget_arcmin is not None)


def parse_objectives(text_or_list, where: str = "--objectives", minimum: int = 1, maximum: int = 3) -> tuple:
    """Objective names from ``"a,b,c"`` or a list; ``minimum`` to ``maximum`` distinct registered names."""
    names = [s.strip() for s in text_or_list.split(",") if s.strip()] if isinstance(text_or_list, str) else list(text_or_list)
    if not names:
        raise ConfigError(f"{where}={text_or_list!r}: give {minimum} to {maximum} of {', '.join(OBJECTIVES)}")
    for n in names:
        if n not in OBJECTIVES:
            raise ConfigError(f"{where}: unknown objective {n!r}; choose from {', '.join(OBJECTIVES)}")
    if len(set(names)) != len(names):
        raise ConfigError(f"{where}={text_or_list!r}: an objective is given twice")
    if len(names) > maximum:
        raise ConfigError(f"{where}={text_or_list!r}: at most {maximum} (a front of more objectives is not readable)")
    if len(names) < minimum:
        raise ConfigError(f"{where}={text_or_list!r}: give at least {minimum} objectives (a front needs a trade-off)")
    return tuple(names)


@dataclass
class Evaluation:
    """One candidate: its parameters, objectives, margins and whether it is feasible.

    ``objectives`` and ``margins`` are plain floats; a margin is positive when met. ``error`` is
    the message of ``Design`` validation if it failed.
    """

    params: dict
    objectives: dict = field(default_factory=dict)
    margins: dict = field(default_factory=dict)
    error: str | None = None

    @property
    def feasible(self) -> bool:
        """True if the design validated, has margins, and every margin is met (``>= 0``)."""
        return self.error is None and bool(self.margins) and all(v >= 0.0 for v in self.margins.values())

    @property
    def violation(self) -> float:
        """Sum of the violated margins, each divided by its scale (:data:`MARGIN_SCALES`)."""
        return float(sum(max(0.0, -v) / MARGIN_SCALES.get(k, 1.0) for k, v in self.margins.items()))


MARGIN_SCALES = {  # what counts as "one unit" of violation when margins of different units are summed
    "swing": 10.0, "transmission_angle": 5.0, "outer_diameter": 10.0, "te_budget": 10.0, "torque": 5.0,
    "lost_motion_budget": 0.5, "coverage_forward": 1.0, "coverage_reverse": 1.0,
}


def design_params(params: dict) -> dict:
    """The ``Design`` keyword arguments of a candidate (without ``face_width``)."""
    return {k: v for k, v in params.items() if k in Design.keys()}


def outer_diameter(design, ring_wall: float) -> float:
    """``2 (R_ring + ring_wall)`` [mm], ``R_ring`` the largest radius of the ring's actual profile
    sampled at the points of ``swingdrive design`` (``ring_profile_radius_max_mm``)."""
    from swingdrive.geometry import actual_profile

    ring_r = np.linalg.norm(actual_profile(design, np.linspace(0.0, 2 * np.pi, PROFILE_SAMPLES), "ring"), axis=-1)
    return float(2.0 * (ring_r.max() + ring_wall))


def te_p99(design, requirement) -> float:
    """Yield percentile of TE peak-to-peak [arcsec] over ``te_samples`` seeded toleranced assemblies."""
    from swingdrive.analysis.tolerance import monte_carlo
    from swingdrive.config import tolerances_from_table

    res = monte_carlo(design, tolerances_from_table(requirement.tolerances or None, design), samples=requirement.te_samples, seed=requirement.seed,
                      model="linear", combine="loaded")
    return float(np.quantile(res.metric("peak_to_peak"), requirement.yield_) * ARCSEC_PER_RAD)


def evaluate(params: dict, requirement, objectives, *, timings: dict | None = None,
             skip_infeasible: bool = False) -> Evaluation:
    """Objectives and margins of one candidate.

    Parameters
    ----------
    params : dict
        ``Design`` keys plus ``face_width`` [mm].
    requirement : Requirement
    objectives : sequence of str
        Names from :data:`OBJECTIVES`.
    timings : dict, optional
        Accumulates seconds per stage (``"kinematic"``, ``"load"``, ``"monte_carlo"``) for the benchmark.
    skip_infeasible : bool
        Stop after the kinematic margins if one is already violated (the search: such a candidate is
        ranked by its violation alone, its objectives are never used); objectives are then empty.

    Returns
    -------
    Evaluation
        For a candidate that breaks a rule of ``Design`` validation only the geometric margins are
        filled (and ``error``); objectives are then empty.
    """
    import time

    t0 = time.perf_counter()
    tick = timings if timings is not None else {}

    def lap(stage, t):
        now = time.perf_counter()
        tick[stage] = tick.get(stage, 0.0) + now - t
        return now

    ev = Evaluation(dict(params))
    geometric = rules.geometric_margins(params)
    # the required tooth counts (the search only builds these; a design given from outside may not have them)
    ev.margins["ratio"] = 0.0 if (int(params["ring_teeth"]), int(params["waves"])) in requirement.tooth_pairs else -1.0
    ev.margins.update(geometric)
    if min(geometric.values()) <= 0.0:
        ev.error = "breaks a rule of Design validation"
        lap("kinematic", t0)
        return ev
    try:
        design = Design(**design_params(params))
    except DesignError as exc:  # a rule the margins did not see (equality at zero): mark it
        ev.error = str(exc)
        ev.margins["design_validation"] = -1e-3
        lap("kinematic", t0)
        return ev
    from swingdrive.geometry import profile_checks

    checks = profile_checks(design)
    state = rules.mesh_period_state(design)
    fwd, rev = rules.coverage(design, state)
    gamma = rules.min_transmission_angle(design, state)
    undercut = min(checks.ring_undercut_margin_mm, checks.wg_undercut_margin_mm)
    od = outer_diameter(design, requirement.ring_wall)
    values = {"outer_diameter": od, "undercut_margin": undercut, "min_transmission_angle": gamma}
    ev.margins.update(coverage_forward=fwd - 1.0, coverage_reverse=rev - 1.0,
                      undercut=undercut - requirement.min_undercut_margin,
                      transmission_angle=gamma - requirement.min_transmission_angle,
                      outer_diameter=requirement.max_outer_diameter - od)
    t = lap("kinematic", t0)
    if skip_infeasible and min(ev.margins.values()) < 0.0:
        return ev
    if "te_p99" in objectives or requirement.te_budget_arcsec is not None:
        values["te_p99"] = te_p99(design, requirement)
        if requirement.te_budget_arcsec is not None:
            ev.margins["te_budget"] = requirement.te_budget_arcsec - values["te_p99"]
        t = lap("monte_carlo", t)
    if uses_load(requirement, objectives) and undercut < 0.0:
        # an undercut (looping) profile has no single contact per roller: the loaded-drive model does not
        # apply (its relative radius turns negative), so there is nothing to report; the undercut margin
        # already makes the candidate infeasible
        lap("kinematic", t)
        return ev
    if uses_load(requirement, objectives):
        from swingdrive.explore import loaded

        values.update(loaded.load_objectives(design, params.get("face_width"), requirement, objectives, tick))
        ev.margins["torque"] = values["torque_capacity"] - requirement.rated_torque
        if requirement.lost_motion_budget_arcmin is not None:
            ev.margins["lost_motion_budget"] = requirement.lost_motion_budget_arcmin - values["lost_motion_p99"]
    elif requirement.lost_motion_budget_arcmin is not None:
        raise ConfigError("[requirement].lost_motion_budget_arcmin: needs the loaded-drive model (swingdrive.load), "
                          "which is not installed")
    bad = [k for k, v in list(values.items()) + list(ev.margins.items()) if not math.isfinite(v) and k != "roller_gap"
           and k != "rod_roller" and k != "rods_cross"]
    if bad:  # a model outside its range (never seen on a valid, undercut-free design): not a usable candidate
        ev.error = f"non-finite {', '.join(bad)}"
        ev.margins["finite"] = -1.0
        return ev
    ev.objectives = {n: float(values[n]) for n in objectives}
    return ev


def evaluate_design(design, face_width, requirement, objectives) -> Evaluation:
    """:func:`evaluate` for a validated :class:`Design` (e.g. one read back from a written config).

    ``face_width`` [mm] of the rollers, or ``None`` to leave it out of the parameters.
    """
    params = design.to_dict()
    if face_width is not None:
        params["face_width"] = face_width
    return evaluate(params, requirement, objectives)
