"""The design rules of a drive as signed margins, so that a search can be steered back to valid drives.

:class:`swingdrive.design.Design` answers "is this drive buildable?" with yes or an error. An
optimiser needs more: *how far* a candidate is from each rule, so that a population that starts
mostly outside the valid region can climb into it (constraint-domination in NSGA-II ranks
infeasible candidates by their total violation). This module recomputes every rule of
``Design`` validation as a margin (positive = satisfied, in the rule's own unit), plus the rules a
designer adds before accepting a drive:

- ``fit_inner``, ``fit_outer`` [mm]: ``|rc - l| < r0 + r < rc + l`` (the roller touches the WG base
  circle at a real swing angle ``beta0``);
- ``swing`` [deg]: ``beta0 + 2 A < 180 deg``;
- ``roller_gap`` [mm]: neighbouring roller centres stay more than ``2 r`` apart over the cycle;
- ``rod_roller`` [mm]: a roller stays more than ``r`` from its neighbour's rod;
- ``rods_cross`` [mm]: neighbouring rods never cross (the margin is their least distance, negative
  (-1 mm) once they cross);
- ``rod_wg`` [mm]: the rod outside its roller clears the WG actual profile;
- ``coverage_forward``, ``coverage_reverse`` [teeth]: at every WG angle at least one tooth is in its
  lift interval (carries forward torque) and one in its return (carries reverse torque); margin =
  least count minus 1;
- ``undercut`` [mm]: the smaller of the ring and WG undercut margins
  (:func:`swingdrive.geometry.profile_checks`) minus the required margin;
- ``transmission_angle`` [deg]: :func:`min_transmission_angle` minus the required angle.

The clearance margins are computed on the same grids and with the same geometry helpers as
:func:`swingdrive.design.check_clearances`, so a margin is positive exactly where that check
passes (up to the float comparison at zero). The search still builds every accepted candidate with
``Design(...)``: a candidate counts as feasible only if that succeeds.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from swingdrive.design import Design
from swingdrive.geometry import (
    pin_tooth0,
    rod_wg_clearance,
    rotate,
    segment_distance,
    segments_intersect,
)
from swingdrive.kinematics import is_lift, mesh_state

TRANSMISSION_SAMPLES = 181  # WG angles over one mesh period 2 pi / Zb: a 0.2 deg step of WG angle on the
# paper drive; the worst-case transmission angle then moves by < 0.05 deg when the grid is doubled
CLEARANCE_SAMPLES = 720  # as design.check_clearances: one WG revolution in 0.5 deg steps
CROSSED_RODS_MM = -1.0  # margin given to rods that cross (the distance is 0 there and says nothing)
RULE_UNITS = {
    "fit_inner": "mm", "fit_outer": "mm", "swing": "deg", "roller_gap": "mm", "rod_roller": "mm",
    "rods_cross": "mm", "rod_wg": "mm", "coverage_forward": "teeth", "coverage_reverse": "teeth",
    "design_validation": "-",
}


def unchecked_design(params: dict) -> Design:
    """A :class:`Design` with ``params`` set without running its validation (margins only).

    Only for measuring how far a candidate is from the rules: the object may break them and never
    leaves this package as a result.
    """
    d = copy.copy(Design.__new__(Design))
    for key in Design.keys():
        default = Design.__dataclass_fields__[key].default
        object.__setattr__(d, key, params.get(key, default))
    object.__setattr__(d, "ring_teeth", int(d.ring_teeth))
    object.__setattr__(d, "waves", int(d.waves))
    return d


def geometric_margins(params: dict) -> dict:
    """Margins of every rule of ``Design`` validation, for a candidate that may break them.

    Parameters
    ----------
    params : dict
        ``Design`` keyword arguments (tooth counts integral, lengths [mm], ``swing_coefficient`` [rad]).

    Returns
    -------
    dict
        Rule name -> margin (positive = satisfied) in the unit of :data:`RULE_UNITS`. If the roller
        does not fit (``beta0`` undefined) the later rules are not computable and are given the
        fit violation so that the search sees one consistent signal.
    """
    rc, l = float(params["distribution_radius"]), float(params["rod_length"])
    rb = float(params["base_radius"]) + float(params["roller_radius"])
    out = {"fit_inner": rb - abs(rc - l), "fit_outer": rc + l - rb}
    worst = min(out["fit_inner"], out["fit_outer"])
    later = ("swing", "roller_gap", "rod_roller", "rods_cross", "rod_wg")
    if worst <= 0.0:
        out.update(dict.fromkeys(later, worst))
        return out
    d = unchecked_design(params)
    beta_max = d.beta0 + 2.0 * d.swing_coefficient
    out["swing"] = math.degrees(math.pi - beta_max)
    if out["swing"] <= 0.0:
        out.update(dict.fromkeys(later[1:], out["swing"]))
        return out
    out.update(clearance_margins(d))
    return out


def clearance_margins(design, samples: int = CLEARANCE_SAMPLES) -> dict:
    """The clearances of :func:`swingdrive.design.check_clearances` as margins [mm].

    Same grids and helpers as that check: tooth 0 against its neighbour over one WG revolution,
    the rod against the WG profile sampled at :data:`~swingdrive.geometry.CYCLE_SAMPLES` per lobe.
    """
    zb, zh, r = design.movable_teeth, design.waves, design.roller_radius
    phi = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    alpha = design.pivot_angles[:2] if zb > 1 else design.pivot_angles[:1]
    rc = design.distribution_radius
    o2 = np.stack([rc * np.cos(alpha), rc * np.sin(alpha)], -1)
    u = zh * (phi[:, None] - alpha[None, :])
    x, _, _ = pin_tooth0(design, u)
    o1 = rotate(x, alpha[None, :])
    out = {}
    if zb > 1:
        gap = np.linalg.norm(o1[:, 0] - o1[:, 1], axis=-1)
        out["roller_gap"] = float(gap.min() - 2.0 * r)
        d01 = segment_distance(o1[:, 1], o2[None, 0], o1[:, 0])
        d10 = segment_distance(o1[:, 0], o2[None, 1], o1[:, 1])
        out["rod_roller"] = float(min(d01.min(), d10.min()) - r)
        if np.any(segments_intersect(o2[None, 0], o1[:, 0], o2[None, 1], o1[:, 1])):
            out["rods_cross"] = CROSSED_RODS_MM
        else:  # least distance between the two rod segments: an end point to the other segment
            dd = np.concatenate([
                segment_distance(o1[:, 0], o2[None, 1], o1[:, 1]), segment_distance(o1[:, 1], o2[None, 0], o1[:, 0]),
                segment_distance(o2[None, 0], o2[None, 1], o1[:, 1]), segment_distance(o2[None, 1], o2[None, 0], o1[:, 0]),
            ])
            out["rods_cross"] = float(dd.min())
    else:
        out.update(roller_gap=math.inf, rod_roller=math.inf, rods_cross=math.inf)
    out["rod_wg"] = rod_wg_clearance(design, phi, o1, o2)
    return out


def mesh_period_state(design, samples: int = TRANSMISSION_SAMPLES):
    """Mesh state of every tooth over one mesh period ``phi in [0, 2 pi / Zb)`` (it repeats after that:
    shifting ``phi`` by ``2 pi / Zb`` moves tooth ``j`` onto tooth ``j + 1``)."""
    phi = np.linspace(0.0, 2.0 * np.pi / design.movable_teeth, samples, endpoint=False)
    return mesh_state(design, phi)


def min_transmission_angle(design, state=None) -> float:
    """Worst-case transmission angle of the drive [deg].

    The transmission angle of a contact is 90 deg minus its pressure angle
    (:func:`swingdrive.kinematics.mesh_state`): 90 deg is a normal along the driven point's
    velocity, 0 deg a normal across it (self-locking). A tooth drives forward only in its lift
    interval and through both of its contacts in series, so its figure is the smaller of the two
    (WG and ring). At each WG angle the drive is as good as its best driving tooth; the drive's
    figure is the worst of these over a mesh period::

        gamma_min = min_phi max_{j in lift(phi)} min(90 - alpha_WG,j, 90 - alpha_ring,j)

    It is 0 if some WG angle has no driving tooth. The paper's drive gives 21.9 deg.
    """
    state = mesh_period_state(design) if state is None else state
    lift = is_lift(state.phase) & ~state.dwell
    angle = 90.0 - np.degrees(np.maximum(state.pressure_angle_wg, state.pressure_angle_ring))
    best = np.where(lift, angle, -np.inf).max(axis=1)
    return float(max(best.min(), 0.0))


def coverage(design, state=None) -> tuple[int, int]:
    """Least number of teeth in lift (forward torque) and in return (reverse) over a mesh period [teeth].

    Dwell points (where a moment arm vanishes and the tooth gives the ring no torque) count for
    neither.
    """
    state = mesh_period_state(design) if state is None else state
    carry = ~state.dwell
    lift = is_lift(state.phase)
    return int((lift & carry).sum(axis=1).min()), int((~lift & carry).sum(axis=1).min())
