"""Design rules as checks: pass / warn / fail against a stated limit.

A :class:`~swingdrive.design.Design` that exists already meets the hard rules of geometry (the roller
fits, the swing stays below 180 deg, rollers and rods clear each other and the wave generator): those
are raised as errors when the design is built. A design can still be a poor or unusable reducer.
:func:`design_checks` states every rule an engineer checks, with the value found, the limit it is held
against and a one-line verdict, so that the CLI (``swingdrive design``), the web app and the report
show the same rules with the same numbers.

The rules and their limits (docs/design_checks.md explains them at length):

- **Contact coverage** (forward and reverse). Each tooth pushes the ring through the contact N only
  (contacts push, never pull, MODEL.md sect. 9). The ring balance ``sum_j P_K,j OT_j = T`` with
  ``P_K >= 0`` means a torque that drives the ring forward (in its sense of rotation ``s``:
  ``s = +1`` for ``ring_rotation = "same"``, ``-1`` for ``"opposite"``) can only be carried by teeth
  with ``s OT_j > 0``, a reverse (back-driving) torque only by teeth with ``s OT_j < 0``; the rod
  balance ``P_H a_j = P_K b_j`` also needs ``b_j / a_j = O2V / O2U > 0`` so that both contacts of
  the tooth are compressed. At every WG angle at least one tooth must carry each sense, or the ring
  is free there (fail); with only one the whole torque passes through one roller and a single tooth
  error shows undiluted in the output (warn). The count is piecewise constant between the dwell
  instants ``u_j = k pi`` where a tooth's moment arm ``OT`` changes sign, so it is evaluated at those
  instants, at the midpoints between them and on a dense grid: the minimum is exact, not sampled.
- **Pressure angles** of the two stages (WG -> rod, rod -> ring), forward and reverse. At each WG angle
  the best carrying tooth (smallest pressure angle) is what the drive can use; the check holds the
  worst of those over a revolution against two limits. *Near self-locking is a warning; self-locking
  is a failure.* With a friction coefficient ``mu`` at the contact, the friction force ``mu P`` acts
  against the useful component; the stage locks when ``mu tan(alpha) >= 1``, i.e. at
  ``alpha_lock = 90 deg - atan(mu)``. We take ``mu = 0.1`` (the upper end of lubricated steel on
  steel in sliding, 0.05-0.1 in machine-design tables; a roller that turns freely on its pin does
  better, so this is conservative), giving 84.29 deg. The warning threshold is where friction takes
  half the useful force, ``mu tan(alpha) = 0.5``, ``alpha = atan(5) = 78.69 deg``: above it the
  stage's efficiency and the margin against locking (friction varies with lubrication by a factor
  two) are both poor. The WG stage is a cam with an oscillating (rocker) follower, for which the
  machine-design rule is ``[alpha] = 45 deg`` in the working stroke; it is the warning limit there.
  The transmission angle of the ring stage is ``90 deg - alpha`` and is quoted in the message.
- **Undercut margins**, WG and ring: the smallest radius of curvature of a pitch curve on the
  offset side minus the roller radius ``r`` (:func:`swingdrive.geometry.profile_checks`). Below
  zero the actual profile loops and cannot be made (fail). Below ``0.1 r`` the actual profile has a
  radius under a tenth of the roller's: the relative radius there is below ``r / 11`` and the Hertz
  pressure ``p0 ~ sqrt(1 / R')`` at least ``sqrt(5.5) = 2.3`` times that of a roller on a profile of
  its own radius, and a 6 um profile error is a larger share of the radius (warn).
- **Validation facts** (always pass for a built design, with their margins): the roller fits
  ``|rc - l| < r0 + r < rc + l``, the swing ``beta0 + 2A < 180 deg``, neighbouring rollers, roller
  and neighbouring rod, rods and WG clear each other.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

FRICTION_COEFFICIENT = 0.1  # [-] lubricated steel on steel, sliding, upper end (conservative; see module docstring)
SELF_LOCKING_DEG = 90.0 - math.degrees(math.atan(FRICTION_COEFFICIENT))  # 84.29 deg: mu tan(alpha) = 1
NEAR_LOCKING_DEG = math.degrees(math.atan(0.5 / FRICTION_COEFFICIENT))  # 78.69 deg: mu tan(alpha) = 0.5
WG_PRESSURE_LIMIT_DEG = 45.0  # [deg] cam with oscillating follower, working stroke (machine-design rule)
UNDERCUT_WARN_FRACTION = 0.1  # warn when the actual profile's radius falls below 0.1 r (Hertz p0 x 2.3 or more)
COVERAGE_GRID = 1440  # dense WG-angle samples per symmetry period, on top of the exact event instants
ARM_TOL = 1e-9  # [mm] |OT| below which a tooth is at a dwell point and carries nothing (kinematics.DWELL_TOL)

STATUSES = ("pass", "warn", "fail")


@dataclass(frozen=True)
class Check:
    """One design rule held against its limit.

    Attributes
    ----------
    name : str
        Plain name of the rule, e.g. ``"contact coverage, forward torque"``.
    status : {"pass", "warn", "fail"}
    value : float or None
        What the design gives [unit]; ``None`` if the rule has no number.
    limit : str
        The limit in words with its number, e.g. ``">= 1 (warn below 2)"``.
    unit : str
        Unit of ``value`` (``""`` for counts).
    message : str
        One sentence: the verdict and, for a warning or failure, what to change.
    """

    name: str
    status: str
    value: float | None
    limit: str
    unit: str
    message: str

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"status={self.status!r}: choose one of {', '.join(STATUSES)}")

    def to_dict(self) -> dict:
        """Plain JSON-ready fields; a value that is not finite (no neighbour, no carrying tooth) becomes ``None``."""
        out = asdict(self)
        if isinstance(out["value"], float) and not math.isfinite(out["value"]):
            out["value"] = None
        return out


def _angles(design) -> np.ndarray:
    """WG angles [rad] over one symmetry period ``2 pi / Zb``: a dense grid, the dwell instants and their midpoints.

    Shifting the WG by ``2 pi / Zb`` moves every tooth onto its neighbour's phase, so one period
    covers every state of the drive. Tooth ``j`` is at a dwell point (``OT_j = 0``) where
    ``Zh (phi - alpha_j) = k pi``.
    """
    zb, zh = design.movable_teeth, design.waves
    period = 2.0 * math.pi / zb
    alpha = design.pivot_angles
    k = np.arange(2 * zh)  # every dwell instant of one WG revolution
    events = (alpha[:, None] + k[None, :] * math.pi / zh).ravel()
    events = np.mod(events, period)
    events = np.unique(np.concatenate([events, [0.0, period]]))
    mids = 0.5 * (events[1:] + events[:-1])
    grid = np.linspace(0.0, period, COVERAGE_GRID, endpoint=False)
    return np.unique(np.concatenate([events[:-1], mids, grid]))


@dataclass(frozen=True)
class _Carry:
    """Per WG angle and tooth: which teeth carry forward / reverse torque and their pressure angles [deg]."""

    forward: np.ndarray
    reverse: np.ndarray
    wg_deg: np.ndarray
    ring_deg: np.ndarray


def carrying_teeth(design, wg_angle) -> _Carry:
    """Which teeth can carry forward and reverse ring torque at the given WG angles [rad].

    A tooth carries forward torque where ``s OT > 0`` (``s`` = +1 if the ring turns the same way as
    the WG, -1 if opposite) and reverse torque where ``s OT < 0``, in both cases only if
    ``O2V / O2U > 0`` (both of its contacts are compressed, MODEL.md sect. 9). Boolean arrays of
    shape ``(n_angles, Zb)``.
    """
    from swingdrive.kinematics import mesh_state

    st = mesh_state(design, wg_angle)
    s = design.direction
    both_push = st.O2V * st.O2U > 0.0
    arm = s * st.OT
    return _Carry(
        forward=(arm > ARM_TOL) & both_push,
        reverse=(arm < -ARM_TOL) & both_push,
        wg_deg=np.degrees(st.pressure_angle_wg),
        ring_deg=np.degrees(st.pressure_angle_ring),
    )


def _best(carry, stage, sense):
    mask = carry.forward if sense == "forward" else carry.reverse
    deg = carry.wg_deg if stage == "WG-stage" else carry.ring_deg
    return np.where(mask, deg, np.inf).min(axis=1)  # best carrying tooth per WG angle


def worst_best_pressure_angle(design, stage: str, sense: str, phi=None, carry=None) -> float:
    """Worst over the WG angle of the best carrying tooth's pressure angle [deg] (``inf`` if no tooth carries somewhere).

    The best-tooth curve is the lower envelope of the teeth's curves, so its maximum sits where two
    teeth's curves cross, between grid points: the grid maximum is refined by two rounds of a finer
    grid over its neighbouring steps (each 64 times finer), which brings the error below 1e-6 deg.
    """
    if phi is None:
        phi = _angles(design)
        carry = carrying_teeth(design, phi)
    best = _best(carry, stage, sense)
    if not np.all(np.isfinite(best)):
        return math.inf
    k = int(np.argmax(best))
    value = float(best[k])
    lo, hi = phi[max(k - 1, 0)], phi[min(k + 1, phi.size - 1)]
    for _ in range(2):
        fine = np.linspace(lo, hi, 129)
        b = _best(carrying_teeth(design, fine), stage, sense)
        j = int(np.argmax(b))
        value = max(value, float(b[j]))
        lo, hi = fine[max(j - 1, 0)], fine[min(j + 1, fine.size - 1)]
    return value


def _coverage_check(sense: str, count: int) -> Check:
    name = f"contact coverage ({sense} torque)"
    limit = ">= 1 tooth at every WG angle (warn below 2)"
    if count < 1:
        status = "fail"
        msg = (f"at some WG angle no tooth can carry {sense} torque: the ring is free there "
               f"(more movable teeth: more ring teeth for the same waves)")
    elif count < 2:
        status = "warn"
        msg = (f"at some WG angle a single tooth carries all {sense} torque: its errors reach the output "
               f"undiluted and it takes the whole load (more movable teeth)")
    else:
        status = "pass"
        msg = f"at least {count} teeth share {sense} torque at every WG angle"
    return Check(name, status, float(count), limit, "", msg)


def _pressure_check(stage: str, sense: str, worst_best: float, warn_deg: float) -> Check:
    name = f"{stage} pressure angle ({sense})"
    limit = f"<= {warn_deg:.2f} deg (near self-locking above; locks at {SELF_LOCKING_DEG:.2f} deg, mu = {FRICTION_COEFFICIENT:g})"
    if stage == "WG-stage":
        limit = f"<= {warn_deg:.0f} deg (rocker cam rule; locks at {SELF_LOCKING_DEG:.2f} deg, mu = {FRICTION_COEFFICIENT:g})"
    if not math.isfinite(worst_best):
        return Check(name, "fail", None, limit, "deg",
                     f"at some WG angle no tooth carries {sense} torque (see contact coverage)")
    trans = f"transmission angle {90.0 - worst_best:.2f} deg"
    if worst_best >= SELF_LOCKING_DEG:
        status = "fail"
        msg = (f"at some WG angle the best {sense}-carrying tooth is at {worst_best:.2f} deg ({trans}): "
               f"the stage self-locks with friction (a larger swing_coefficient steepens the profile)")
    elif worst_best > warn_deg:
        status = "warn"
        msg = (f"near self-locking: the best {sense}-carrying tooth reaches {worst_best:.2f} deg ({trans}); "
               f"friction takes over half the useful force (a larger swing_coefficient steepens the profile)")
    else:
        status = "pass"
        msg = f"worst over a revolution of the best {sense}-carrying tooth: {worst_best:.2f} deg ({trans})"
    return Check(name, status, float(worst_best), limit, "deg", msg)


def _undercut_check(member: str, margin: float, r: float) -> Check:
    label = {"wg": "wave generator", "ring": "ring"}[member]
    warn = UNDERCUT_WARN_FRACTION * r
    name = f"undercut margin ({label})"
    limit = f"> 0 mm (warn below {warn:.3g} mm = {UNDERCUT_WARN_FRACTION:g} r)"
    if margin < 0.0:
        status = "fail"
        msg = (f"{label} profile undercut: its pitch curve bends with a radius {-margin:.3f} mm below "
               f"the roller radius, the actual profile loops (reduce swing_coefficient or roller_radius)")
    elif margin < warn:
        status = "warn"
        msg = (f"the {label} profile's radius of curvature is only {margin:.3f} mm: high contact pressure, "
               f"close to undercut (reduce swing_coefficient or roller_radius)")
    else:
        status = "pass"
        msg = ("never bends toward the offset side" if math.isinf(margin)
               else f"the {label} actual profile keeps a radius of curvature of at least {margin:.3f} mm")
    return Check(name, status, float(margin), limit, "mm", msg)


def design_checks(design) -> list[Check]:
    """Every design rule of the drive as a :class:`Check` (see the module docstring for the limits).

    Parameters
    ----------
    design : Design

    Returns
    -------
    list of Check
        In this order: contact coverage (forward, reverse), pressure angles (WG stage and ring
        stage, forward and reverse), undercut margins (WG, ring), then the validation facts of
        :class:`~swingdrive.design.Design` with their margins.
    """
    from swingdrive.geometry import clearances, profile_checks

    phi = _angles(design)
    carry = carrying_teeth(design, phi)
    out = [
        _coverage_check("forward", int(carry.forward.sum(axis=1).min())),
        _coverage_check("reverse", int(carry.reverse.sum(axis=1).min())),
    ]
    for sense in ("forward", "reverse"):
        for stage, warn in (("WG-stage", WG_PRESSURE_LIMIT_DEG), ("ring-stage", NEAR_LOCKING_DEG)):
            out.append(_pressure_check(stage, sense, worst_best_pressure_angle(design, stage, sense, phi, carry), warn))
    # The best transmission uses the same tooth for both stages only if one tooth is best at both;
    # the checks above hold each stage separately, the weaker statement a designer reads first.
    pc = profile_checks(design)
    out.append(_undercut_check("wg", pc.wg_undercut_margin_mm, design.roller_radius))
    out.append(_undercut_check("ring", pc.ring_undercut_margin_mm, design.roller_radius))

    rc, l, r0, r = design.distribution_radius, design.rod_length, design.base_radius, design.roller_radius
    fit = min(r0 + r - abs(rc - l), rc + l - (r0 + r))
    out.append(Check("roller fits between pivot circle and rod reach", "pass", fit,
                     "|rc - l| < r0 + r < rc + l", "mm", f"r0 + r = {r0 + r:g} mm lies {fit:.3g} mm inside the range"))
    beta_max = math.degrees(design.beta0 + 2.0 * design.swing_coefficient)
    out.append(Check("largest swing angle", "pass", beta_max, "< 180 deg", "deg",
                     f"beta0 + 2A = {beta_max:.2f} deg"))
    c = clearances(design)
    for name, value in (("clearance between neighbouring rollers", c.roller_gap_mm),
                        ("clearance roller to neighbouring rod", c.roller_rod_mm),
                        ("clearance rod to wave generator", c.rod_wg_mm)):
        msg = "a single movable tooth has no neighbour" if math.isinf(value) else f"smallest over a revolution: {value:.3f} mm"
        out.append(Check(name, "pass" if value > 0.0 else "fail", value, "> 0 mm", "mm", msg))
    out.append(Check("neighbouring rods do not cross", "fail" if c.rods_cross else "pass", None, "no crossing", "",
                     "the rods cross during the cycle" if c.rods_cross else "the rods never cross"))
    return out


def worst_status(checks) -> str:
    """``"fail"`` if any check fails, else ``"warn"`` if any warns, else ``"pass"``."""
    statuses = {c.status for c in checks}
    return "fail" if "fail" in statuses else "warn" if "warn" in statuses else "pass"
