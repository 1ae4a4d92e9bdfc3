"""Geometry of the drive: pin positions, conjugate pitch curves, actual profiles, curvature, clearances.

Frames and signs are those of MODEL.md sect. 2: the fixed (separator) frame has its origin on the
common axis, angles counter-clockwise positive; pivot ``j`` sits at ``alpha_j = 2 pi j / Zb`` and
the pin of rod ``j`` at ``O1_j = O2_j - l (cos(alpha_j + beta_j), sin(alpha_j + beta_j))``.

Profiles are conjugate by construction (MODEL.md sect. 4): the pitch curve of a member is the
locus of the roller centre ``O1`` seen from that member's body frame, and the actual profile is
the envelope of the roller circle, i.e. the offset of the pitch curve by ``r`` (inwards for the
wave generator, outwards for the ring). Every quantity of tooth ``j`` at phase ``u`` is that of
tooth 0 at the same phase rotated by ``alpha_j``, so the functions below work on tooth 0 and the
kinematics rotate.

All functions are vectorised over the phase ``u`` [rad] and return arrays with a trailing axis
of length 2 for points and vectors [mm].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swingdrive.exceptions import DesignError
from swingdrive.motion import motion_law

CYCLE_SAMPLES = 2048  # phase samples per tooth cycle for curvature and clearance checks:
# the harmonic law's ring tip curvature settles to 1e-4 relative at this density.


def rotate(vec, angle):
    """Rotate 2-D vectors ``vec[..., 2]`` counter-clockwise by ``angle`` [rad] (broadcasting)."""
    vec = np.asarray(vec, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    x, y = vec[..., 0], vec[..., 1]
    return np.stack([c * x - s * y, s * x + c * y], -1)


def perp(vec):
    """``J vec``: rotate by +90 deg."""
    return np.stack([-vec[..., 1], vec[..., 0]], -1)


def cross(a, b):
    """2-D cross product ``a x b = a_x b_y - a_y b_x``."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def dot(a, b):
    """2-D dot product ``a . b = a_x b_x + a_y b_y`` over the trailing axis (broadcasting)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def unit(vec):
    """Unit vectors ``vec / |vec|`` along the trailing axis (dimensionless; ``vec`` in any unit)."""
    return vec / np.linalg.norm(vec, axis=-1, keepdims=True)


def swing_angle(design, u):
    """Swing angle of the rod ``beta(u) = beta0 + A m(u)`` and its phase derivatives.

    Parameters
    ----------
    design : Design
    u : array_like
        Tooth phase [rad] (MODEL.md sect. 2: ``u_j = Zh (phi - alpha_j)``).

    Returns
    -------
    beta [rad], dbeta/du [-], d2beta/du2 [1/rad]
    """
    m, dm, d2m = motion_law(u, design.motion_law)
    a = design.swing_coefficient
    return design.beta0 + a * m, a * dm, a * d2m


def pin_tooth0(design, u):
    """Pin centre ``O1_0`` of tooth 0 at phase ``u`` in the fixed frame and its phase derivatives.

    ``X(u) = (rc - l cos beta, -l sin beta)``; ``dX/du = beta' J (X - O2)``.

    Returns
    -------
    X, dX/du, d2X/du2 : ndarray [..., 2] [mm]
    """
    beta, b1, b2 = swing_angle(design, u)
    rc, l = design.distribution_radius, design.rod_length
    x = np.stack([rc - l * np.cos(beta), -l * np.sin(beta)], -1)
    dx_db = np.stack([l * np.sin(beta), -l * np.cos(beta)], -1)
    d2x_db2 = np.stack([l * np.cos(beta), l * np.sin(beta)], -1)
    dx = b1[..., None] * dx_db
    d2x = b2[..., None] * dx_db + (b1**2)[..., None] * d2x_db2
    return x, dx, d2x


def pin_radius(design, beta):
    """``|O O1| = sqrt(rc^2 + l^2 - 2 rc l cos beta)`` [mm]."""
    rc, l = design.distribution_radius, design.rod_length
    return np.sqrt(rc**2 + l**2 - 2.0 * rc * l * np.cos(beta))


def member_rate(design, member: str) -> float:
    """Body rotation per unit phase [rad/rad]: ``1/Zh`` for the wave generator, ``s/Zk`` for the ring."""
    if member == "wg":
        return 1.0 / design.waves
    if member == "ring":
        return design.direction / design.ring_teeth
    raise ValueError(f"member={member!r}: choose 'wg' or 'ring'")


def relative_tangent(design, u, member: str):
    """Velocity of the pin relative to a member per unit phase ``u`` [rad], in the fixed frame (tooth 0) [mm/rad].

    ``dX/du - c J X`` with ``c`` = :func:`member_rate`: the tangent of the member's pitch curve
    rotated into the fixed frame. The contact normal is perpendicular to it.
    """
    x, dx, _ = pin_tooth0(design, u)
    return dx - member_rate(design, member) * perp(x)


def pitch_normal(design, tangent, member: str):
    """Outward unit normal of a member's pitch curve, from its tangent ``dC/du`` (body or fixed frame).

    As ``u`` grows the pitch curve of a member with body rate ``c`` (:func:`member_rate`) turns
    about the axis by ``-2 pi c`` per cycle: clockwise for ``c > 0``, counter-clockwise for
    ``c < 0``. The outward side of a closed curve is to the left of the tangent when it runs
    clockwise, so ``n = sign(c) J t / |t|``. This holds on the whole curve, including stretches
    where the polar angle runs backwards (a hooked ring tooth: a large swing on a ring with many
    teeth), where the test "away from the axis" (a positive dot product with the position) would
    pick the wrong side.
    The relative tangent never vanishes (it would need the rod to point at the axis,
    ``beta = 0`` or ``pi``), so ``n`` is defined everywhere.
    """
    return np.sign(member_rate(design, member)) * unit(perp(np.asarray(tangent, dtype=float)))


def pitch_curve(design, u, member: str):
    """Pitch curve of a member in its body frame, with its first two derivatives (Wei 2020, sect. 2; MODEL.md sect. 4).

    ``Q(u) = Rot(-u/Zh) X(u)`` (wave generator, one lobe per 2 pi of ``u``),
    ``P(u) = Rot(-s u/Zk) X(u)`` (ring, one tooth space per 2 pi of ``u``).

    Returns
    -------
    C, dC/du, d2C/du2 : ndarray [..., 2] [mm]
    """
    u = np.asarray(u, dtype=float)
    c = member_rate(design, member)
    x, dx, d2x = pin_tooth0(design, u)
    ang = -c * u
    curve = rotate(x, ang)
    d1 = rotate(dx - c * perp(x), ang)
    d2 = rotate(d2x - 2.0 * c * perp(dx) - c**2 * x, ang)
    return curve, d1, d2


def actual_profile(design, u, member: str):
    """Actual profile: envelope of the roller circle, the pitch curve offset by ``r``.

    Inner offset for the wave generator (``Q - r n``), outer offset for the ring (``P + r n``),
    with ``n`` the outward normal of the pitch curve (:func:`pitch_normal`). Where the pitch curve
    bends toward the offset side with a radius of curvature below ``r`` the offset loops
    (undercut).

    Parameters
    ----------
    design : Design
    u : array_like
        Tooth phase [rad]; ``u`` in ``[0, 2 pi Zh)`` covers the whole WG, ``[0, 2 pi Zk)`` the
        whole ring.
    member : {"wg", "ring"}

    Returns
    -------
    points : ndarray [..., 2] [mm], body frame of the member.
    """
    curve, d1, _ = pitch_curve(design, u, member)
    n = pitch_normal(design, d1, member)
    return curve + offset_sign(member) * design.roller_radius * n


def outward_curvature(design, u, member: str):
    """Signed curvature of a pitch curve [1/mm], positive where it bends away from the axis.

    ``kappa = (C'' . n) / |C'|^2`` with ``n`` the outward normal. The wave generator profile
    (inner offset) undercuts where ``-kappa > 1/r``; the ring (outer offset) where ``kappa > 1/r``.
    """
    curve, d1, d2 = pitch_curve(design, u, member)
    n = pitch_normal(design, d1, member)
    return dot(d2, n) / dot(d1, d1)


def offset_sign(member: str) -> float:
    """``-1`` for the wave generator (inner offset of its pitch curve), ``+1`` for the ring (outer)."""
    if member not in ("wg", "ring"):
        raise ValueError(f"member={member!r}: choose 'wg' or 'ring'")
    return -1.0 if member == "wg" else 1.0


def profile_curvature(design, u, member: str):
    """Signed curvature of the actual profile [1/mm], positive where it bends away from the axis.

    The actual profile is the offset ``C + s r n`` of the pitch curve (``s`` = :func:`offset_sign`)
    and shares its normal and centre of curvature, so its signed radius is that of the pitch curve
    minus ``s r``: ``kappa_a = kappa / (1 - s r kappa)``. A negative denominator means the offset
    has looped back on itself (undercut); the value is then still returned, with a flipped sign.
    """
    kappa = outward_curvature(design, u, member)
    return kappa / (1.0 - offset_sign(member) * design.roller_radius * kappa)


@dataclass(frozen=True)
class ProfileChecks:
    """Undercut report of both profiles (MODEL.md sect. 3-4).

    Attributes
    ----------
    ring_min_curvature_radius_mm : float
        Smallest radius of curvature of the ring pitch curve where it bends away from the axis
        (toward the ring's offset side) [mm]; ``inf`` if it never does.
    wg_min_curvature_radius_mm : float
        Smallest radius of curvature of the WG pitch curve where it bends toward the axis [mm].
    ring_undercut, wg_undercut : bool
        The radius above is below the roller radius: the actual profile would loop.
    ring_undercut_margin_mm, wg_undercut_margin_mm : float
        Radius minus roller radius [mm]; negative means undercut.
    """

    ring_min_curvature_radius_mm: float
    wg_min_curvature_radius_mm: float
    roller_radius_mm: float

    @property
    def ring_undercut(self) -> bool:
        """True if the ring pitch curve's smallest radius of curvature is below the roller radius."""
        return self.ring_min_curvature_radius_mm < self.roller_radius_mm

    @property
    def wg_undercut(self) -> bool:
        """True if the WG pitch curve's smallest radius of curvature is below the roller radius."""
        return self.wg_min_curvature_radius_mm < self.roller_radius_mm

    @property
    def undercut(self) -> bool:
        """True if either profile (ring or wave generator) is undercut."""
        return self.ring_undercut or self.wg_undercut

    @property
    def ring_undercut_margin_mm(self) -> float:
        """Ring pitch-curve radius of curvature minus roller radius [mm]; negative means undercut."""
        return self.ring_min_curvature_radius_mm - self.roller_radius_mm

    @property
    def wg_undercut_margin_mm(self) -> float:
        """WG pitch-curve radius of curvature minus roller radius [mm]; negative means undercut."""
        return self.wg_min_curvature_radius_mm - self.roller_radius_mm

    def messages(self) -> list[str]:
        """One readable line per undercut profile (radii in [mm]); empty if neither is undercut."""
        out = []
        if self.ring_undercut:
            out.append(
                f"ring profile undercut: pitch-curve radius of curvature {self.ring_min_curvature_radius_mm:.3f} mm "
                f"< roller_radius {self.roller_radius_mm:g} mm (reduce swing_coefficient or roller_radius)"
            )
        if self.wg_undercut:
            out.append(
                f"wave generator profile undercut: pitch-curve radius of curvature {self.wg_min_curvature_radius_mm:.3f} mm "
                f"< roller_radius {self.roller_radius_mm:g} mm"
            )
        return out


def _min_radius(kappa):
    """Smallest radius 1/kappa over the samples where kappa > 0 (inf if none)."""
    pos = kappa[kappa > 0.0]
    return float(1.0 / pos.max()) if pos.size else math.inf


def profile_checks(design, samples: int = CYCLE_SAMPLES) -> ProfileChecks:
    """Radii of curvature [mm] that decide undercut, sampled at ``samples`` phases over one full tooth cycle."""
    u = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    ring = _min_radius(outward_curvature(design, u, "ring"))
    wg = _min_radius(-outward_curvature(design, u, "wg"))
    return ProfileChecks(ring, wg, design.roller_radius)


def segment_distance(p, a, b):
    """Distance from points ``p`` to segments ``a-b`` (broadcasting over leading axes)."""
    ab = b - a
    t = np.clip(dot(p - a, ab) / dot(ab, ab), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


def segments_intersect(a, b, c, d):
    """Proper intersection of segments a-b and c-d (broadcasting)."""
    d1 = cross(b - a, c - a)
    d2 = cross(b - a, d - a)
    d3 = cross(d - c, a - c)
    d4 = cross(d - c, b - c)
    return (d1 * d2 < 0.0) & (d3 * d4 < 0.0)


@dataclass(frozen=True)
class Clearances:
    """Smallest clearances of the assembled drive over one WG revolution (tooth 0 against tooth 1).

    Attributes
    ----------
    roller_gap_mm : float
        Smallest distance between neighbouring roller surfaces, ``|O1_0 - O1_1| - 2 r`` [mm]
        (``inf`` with a single movable tooth).
    roller_rod_mm : float
        Smallest distance from a roller surface to the neighbouring rod's centre line [mm].
    rods_cross : bool
        Neighbouring rods cross at some instant.
    rod_wg_mm : float
        Smallest clearance between rod 0 (outside its roller) and the WG actual profile, radial in
        the WG body frame [mm]; negative is penetration.
    """

    roller_gap_mm: float
    roller_rod_mm: float
    rods_cross: bool
    rod_wg_mm: float


def clearances(design, samples: int = 720) -> Clearances:
    """Clearances [mm] between neighbouring rollers and rods and between a rod and the WG.

    Computed over one full WG revolution divided into ``samples`` steps, for tooth 0 against its
    neighbour 1 (every pair of neighbours sees the same relative motion, shifted in time):

    - rollers: ``|O1_0 - O1_1| - 2 r``;
    - rod 0 against roller 1 and rod 1 against roller 0: distance from pin to segment minus ``r``;
    - rods 0 and 1 do not cross;
    - rod 0 against the wave generator: every point of the rod outside its roller against the WG
      actual profile (compared in the WG body frame, in polar form).
    """
    zb, zh, r = design.movable_teeth, design.waves, design.roller_radius
    phi = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    alpha = design.pivot_angles[:2] if zb > 1 else design.pivot_angles[:1]
    rc = design.distribution_radius
    o2 = np.stack([rc * np.cos(alpha), rc * np.sin(alpha)], -1)  # (k, 2)
    u = zh * (phi[:, None] - alpha[None, :])  # (n, k)
    x, _, _ = pin_tooth0(design, u)
    o1 = rotate(x, alpha[None, :])  # (n, k, 2)
    roller_gap, roller_rod, rods_cross = math.inf, math.inf, False
    if zb > 1:
        roller_gap = float(np.linalg.norm(o1[:, 0] - o1[:, 1], axis=-1).min() - 2.0 * r)
        d01 = segment_distance(o1[:, 1], o2[None, 0], o1[:, 0])
        d10 = segment_distance(o1[:, 0], o2[None, 1], o1[:, 1])
        roller_rod = float(min(d01.min(), d10.min()) - r)
        rods_cross = bool(np.any(segments_intersect(o2[None, 0], o1[:, 0], o2[None, 1], o1[:, 1])))
    return Clearances(roller_gap, roller_rod, rods_cross, rod_wg_clearance(design, phi, o1, o2))


def rod_wg_clearance(design, phi, o1, o2) -> float:
    """Smallest radial clearance [mm] between rod 0 (outside its roller) and the WG actual profile.

    Compared in the WG body frame, in polar form, the profile sampled at :data:`CYCLE_SAMPLES` per lobe.
    ``phi`` [rad]: WG angles (n,); ``o1`` [mm]: roller centres (n, k, 2); ``o2`` [mm]: pivots (k, 2);
    tooth 0 is column 0. Negative is penetration. Shared by :func:`clearances` and
    :func:`swingdrive.explore.rules.clearance_margins`.
    """
    zh, r = design.waves, design.roller_radius
    wg_u = np.linspace(0.0, 2.0 * np.pi, CYCLE_SAMPLES, endpoint=False)
    wg = actual_profile(design, wg_u, "wg")
    wg_ang = np.mod(np.arctan2(wg[:, 1], wg[:, 0]), 2.0 * np.pi)
    order = np.argsort(wg_ang)
    wg_ang, wg_rad = wg_ang[order], np.linalg.norm(wg, axis=-1)[order]
    # One lobe covers 2 pi / Zh of body angle; the other lobes are its rotated copies.
    lobes = np.arange(zh)
    wg_ang = np.mod(wg_ang[None, :] - 2.0 * np.pi * lobes[:, None] / zh, 2.0 * np.pi).ravel()
    wg_rad = np.broadcast_to(wg_rad, (zh, wg_rad.size)).ravel()
    order = np.argsort(wg_ang)
    wg_ang, wg_rad = wg_ang[order], wg_rad[order]
    l = design.rod_length
    frac = np.linspace(0.0, max(0.0, 1.0 - r / l), 16)  # points from the pivot to the roller rim
    pts = o2[None, None, 0] + frac[None, :, None] * (o1[:, None, 0] - o2[None, None, 0])  # (n, f, 2)
    body = rotate(pts, -phi[:, None])
    ang = np.mod(np.arctan2(body[..., 1], body[..., 0]), 2.0 * np.pi)
    rad_wg = np.interp(ang, wg_ang, wg_rad, period=2.0 * np.pi)
    return float((np.linalg.norm(body, axis=-1) - rad_wg).min())


# --- undercut limit of the swing coefficient ----------------------------------------------------


def _with_swing(design, swing_coefficient):
    """A copy of ``design`` with another swing coefficient, without re-running validation.

    Only for curvature studies: the copy may break a clearance rule, so it never leaves this module.
    """
    import copy

    other = copy.copy(design)
    object.__setattr__(other, "swing_coefficient", float(swing_coefficient))
    return other


def undercut_limit(design, member: str = "ring", samples: int = CYCLE_SAMPLES) -> float:
    """Largest swing coefficient ``A`` [rad] for which ``member`` stays free of undercut.

    All other dimensions are those of ``design``. The smallest pitch-curve radius of curvature on
    the offset side (:func:`profile_checks`) falls as ``A`` grows (a larger swing sharpens the ring
    tooth tip); the limit is where it equals the roller radius ``r``, found by bracketing on a grid
    and then bisection (MODEL.md sect. 3: Wei 2020, sect. 5 takes ``A = 0.18`` from its ref. [17],
    the authors' profile-design paper (ICIRA 2019), which chooses ``A`` as large as this rule allows). Searched up to the swing rule ``beta0 + 2 A < pi``; returns ``inf`` if
    the member never undercuts in that range, ``0.0`` if it undercuts for every ``A``.

    Parameters
    ----------
    design : Design
    member : {"ring", "wg"}
    samples : int
        Phase samples per cycle for the curvature [-].

    Returns
    -------
    float
        The limit of ``A`` [rad], to about 1e-6 rad.
    """
    sign = offset_sign(member)
    u = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    r = design.roller_radius

    def margin(a):
        kappa = sign * outward_curvature(_with_swing(design, a), u, member)
        return r * float(kappa.max()) - 1.0  # > 0: undercut (radius below r on the offset side)

    a_max = 0.5 * (math.pi - design.beta0) * (1.0 - 1e-9)
    grid = np.linspace(0.0, a_max, 65)[1:]
    values = [margin(a) for a in grid]
    if values[0] > 0.0:
        return 0.0
    hits = [k for k, v in enumerate(values) if v > 0.0]
    if not hits:
        return math.inf
    lo, hi = grid[hits[0] - 1], grid[hits[0]]
    while hi - lo > 1e-7:
        mid = 0.5 * (lo + hi)
        if margin(mid) > 0.0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


# --- manufacturing polylines ----------------------------------------------------------------------

DEFAULT_CHORD_TOL = 1e-3  # [mm] 1 um: well below the 6 um component errors the paper studies
_MAX_TURN = 0.25  # [rad] largest tangent turn of one segment, so that flat stretches keep their shape
_CHECK_POINTS = 9  # interior points per segment at which the chord deviation is measured


@dataclass(frozen=True)
class ProfilePolyline:
    """A closed polyline approximating a whole member's profile within a chord tolerance.

    Attributes
    ----------
    member : str
        ``"wg"`` or ``"ring"``.
    curve : str
        ``"actual"`` (the roller envelope, what is manufactured) or ``"pitch"``.
    points : ndarray (n, 2)
        Vertices [mm] in the member's body frame, counter-clockwise, first vertex not repeated.
    phase : ndarray (n,)
        Tooth phase ``u`` [rad] of each vertex (exact points of the curve).
    chord_tol : float
        Requested tolerance [mm].
    max_chord_deviation : float
        Largest distance [mm] from the true curve to the polyline, measured at
        ``_CHECK_POINTS`` interior points of every segment.
    """

    member: str
    curve: str
    points: np.ndarray
    phase: np.ndarray
    chord_tol: float
    max_chord_deviation: float


def _curve_points(design, u, member, curve):
    if curve == "actual":
        return actual_profile(design, u, member)
    if curve == "pitch":
        return pitch_curve(design, u, member)[0]
    raise ValueError(f"curve={curve!r}: choose 'actual' or 'pitch'")


def _chord_deviation(design, u_a, u_b, member, curve):
    """Largest distance of the curve between ``u_a`` and ``u_b`` from the chord, per segment [mm]."""
    t = np.linspace(0.0, 1.0, _CHECK_POINTS + 2)[1:-1]
    uu = u_a[:, None] + t[None, :] * (u_b - u_a)[:, None]
    pts = _curve_points(design, uu, member, curve)
    a = _curve_points(design, u_a, member, curve)[:, None, :]
    b = _curve_points(design, u_b, member, curve)[:, None, :]
    return segment_distance(pts, a, b).max(axis=1)


def profile_polyline(design, member: str, chord_tol: float = DEFAULT_CHORD_TOL, curve: str = "actual") -> ProfilePolyline:
    """Closed polyline of a whole member (all WG lobes or all ring tooth spaces) for manufacturing.

    Vertices are exact points of the curve. Their spacing follows the curvature: an arc of radius
    ``rho`` whose tangent turns by ``dtheta`` departs from its chord by the sagitta
    ``rho (1 - cos(dtheta / 2))``, so a segment may turn by at most
    ``dtheta_max = 2 arccos(1 - tol / rho)`` (capped at ``_MAX_TURN``). The tangent of the actual
    profile turns at the rate of the pitch curve's normal, ``|kappa| |C'|`` per unit phase, and its
    radius is ``1 / |kappa_a|`` (:func:`profile_curvature`). Segments are placed by equidistributing
    ``turn rate / dtheta_max`` over a cycle; then every segment's deviation is measured at interior
    points and any segment above ``chord_tol`` is split until none is.

    Parameters
    ----------
    design : Design
    member : {"wg", "ring"}
    chord_tol : float
        Largest allowed distance between the curve and its polyline [mm], > 0.
    curve : {"actual", "pitch"}

    Returns
    -------
    ProfilePolyline

    Raises
    ------
    DesignError
        If the actual profile is undercut (the offset loops, no manufacturable curve exists), or if
        ``chord_tol`` is not a positive number.
    """
    if not (isinstance(chord_tol, (int, float)) and math.isfinite(chord_tol) and chord_tol > 0.0):
        raise DesignError(f"chord_tol={chord_tol!r} mm: must be a positive number")
    offset_sign(member)  # validates the member name before any work
    if curve == "actual":
        checks = profile_checks(design)
        if (checks.ring_undercut if member == "ring" else checks.wg_undercut):
            radius = checks.ring_min_curvature_radius_mm if member == "ring" else checks.wg_min_curvature_radius_mm
            raise DesignError(
                f"swing_coefficient={design.swing_coefficient:g} rad: the {member} profile is undercut "
                f"(pitch-curve radius of curvature {radius:.3f} mm < roller_radius {design.roller_radius:g} mm), "
                f"its actual profile loops and cannot be exported"
            )
    cycles = design.waves if member == "wg" else design.ring_teeth
    # Dense grid over one cycle: turn rate and allowed turn per segment.
    u = np.linspace(0.0, 2.0 * np.pi, 8 * CYCLE_SAMPLES + 1)
    _, d1, _ = pitch_curve(design, u, member)
    kappa = outward_curvature(design, u, member)
    turn_rate = np.abs(kappa) * np.linalg.norm(d1, axis=-1)
    rho = 1.0 / np.maximum(np.abs(profile_curvature(design, u, member) if curve == "actual" else kappa), 1e-300)
    cos_half = np.clip(1.0 - chord_tol / rho, -1.0, 1.0)
    max_turn = np.minimum(2.0 * np.arccos(cos_half), _MAX_TURN)
    density = turn_rate / max_turn
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(u))])
    n_seg = max(int(math.ceil(1.2 * cum[-1])), 8)
    knots = np.interp(np.linspace(0.0, cum[-1], n_seg + 1), cum, u)
    knots[0], knots[-1] = 0.0, 2.0 * np.pi
    knots = np.unique(knots)
    for _ in range(40):
        dev = _chord_deviation(design, knots[:-1], knots[1:], member, curve)
        bad = dev > chord_tol
        if not bad.any():
            break
        mids = 0.5 * (knots[:-1] + knots[1:])[bad]
        knots = np.sort(np.concatenate([knots, mids]))
    else:  # pragma: no cover - the curve is smooth, splitting converges quadratically
        raise DesignError(f"chord_tol={chord_tol:g} mm: could not reach the tolerance")
    cycle_u = knots[:-1]
    phase = (cycle_u[None, :] + 2.0 * np.pi * np.arange(cycles)[:, None]).ravel()
    points = _curve_points(design, phase, member, curve)
    if member_rate(design, member) > 0.0:  # the curve runs clockwise with u: reverse to CCW
        points, phase = points[::-1], phase[::-1]
    return ProfilePolyline(member, curve, points, phase, float(chord_tol), float(dev.max()))
