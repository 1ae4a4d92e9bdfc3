"""Kinematics of the ideal drive: contact points, normals, moment arms and instantaneous ratios.

For every tooth ``j`` and WG angle ``phi`` this module gives the mesh state of MODEL.md sect. 4:
the pin ``O1``, the contact points ``M`` (wave generator) and ``N`` (ring), the unit normals
``n_H`` (from ``M`` to ``O1``) and ``n_K`` (from ``O1`` to ``N``), the signed moment arms

    OR  = O1 x n_H,   O2U = (O1 - O2) x n_H,   OT = O1 x n_K,   O2V = (O1 - O2) x n_K

(2-D cross products; Wei 2020, eqs (19)-(22) give their magnitudes) and the instantaneous ratios
``i_H = O2U / OR`` and ``i_K = OT / O2V`` (Wei 2020, eqs (23)-(24)). The signed version follows from
equal normal velocities at each contact: ``omega_H OR = omega_B O2U`` and
``omega_B O2V = omega_K OT``, hence ``i_H i_K = omega_H / omega_K = s i`` at every point where the
moment arms ``OR`` and ``OT`` do not vanish. They vanish at the dwell points ``u = 0, pi``, where
the normals pass through the axis and ``i_H``, ``i_K`` are infinite or zero: the ratios are
returned as ``inf``/``nan``-free values with ``dwell`` flags, and callers mask them.

Pressure angles are the angles between the contact normal and the velocity of the driven point:
the pin ``O1`` (velocity along ``J (O1 - O2)``) at the WG mesh, the ring point ``N`` (velocity along
``J N``) at the ring mesh. ``gamma_1`` of Wei 2020, eqs (13)-(14) is the ring-mesh pressure angle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swingdrive.geometry import cross, dot, perp, pin_tooth0, pitch_normal, relative_tangent, rotate, swing_angle, unit

DWELL_TOL = 1e-9  # |moment arm| [mm] below which a point counts as a dwell point (ratios undefined)


def tooth_phase(design, wg_angle, teeth):
    """Unwrapped phase ``u_j = Zh (phi - alpha_j)`` [rad] (MODEL.md sect. 2), shape (n_phi, n_teeth)."""
    phi = np.atleast_1d(np.asarray(wg_angle, dtype=float))
    alpha = design.pivot_angles[np.asarray(teeth)]
    return design.waves * (phi[:, None] - alpha[None, :])


def is_lift(u):
    """True in the lift interval ``u mod 2 pi`` in ``[0, pi]``."""
    return np.mod(u, 2.0 * np.pi) <= np.pi


@dataclass(frozen=True)
class MeshState:
    """Mesh state of the ideal drive; arrays of shape ``(n_phi, n_teeth)`` (points ``(..., 2)``).

    Lengths in mm, angles in rad, in the fixed frame.
    """

    wg_angle: np.ndarray
    teeth: np.ndarray
    phase: np.ndarray
    beta: np.ndarray
    dbeta_du: np.ndarray
    O2: np.ndarray
    O1: np.ndarray
    M: np.ndarray
    N: np.ndarray
    n_H: np.ndarray
    n_K: np.ndarray
    OR: np.ndarray
    O2U: np.ndarray
    OT: np.ndarray
    O2V: np.ndarray
    pressure_angle_wg: np.ndarray
    pressure_angle_ring: np.ndarray

    @property
    def lift(self):
        """True where the tooth is in its lift interval (``phase mod 2 pi`` in ``[0, pi]``), see :func:`is_lift`."""
        return is_lift(self.phase)

    @property
    def dwell(self):
        """Points where a moment arm vanishes and the instantaneous ratios are undefined."""
        return (np.abs(self.OR) < DWELL_TOL) | (np.abs(self.OT) < DWELL_TOL)

    @property
    def i_H(self):
        """First-stage instantaneous ratio ``O2U / OR`` (Wei 2020, eq. (23)); ``nan`` at dwell points."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.dwell, np.nan, self.O2U / self.OR)

    @property
    def i_K(self):
        """Second-stage instantaneous ratio ``OT / O2V`` (Wei 2020, eq. (24)); ``nan`` at dwell points."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.dwell, np.nan, self.OT / self.O2V)


def mesh_state(design, wg_angle, teeth=None) -> MeshState:
    """Ideal mesh state of the given teeth at the given WG angles.

    Parameters
    ----------
    design : Design
    wg_angle : array_like
        WG angles ``phi`` [rad].
    teeth : array_like of int, optional
        Tooth indices ``j`` in ``[0, Zb)``; default all teeth.
    """
    if teeth is None:
        teeth = np.arange(design.movable_teeth)
    teeth = np.atleast_1d(np.asarray(teeth, dtype=int))
    phi = np.atleast_1d(np.asarray(wg_angle, dtype=float))
    u = tooth_phase(design, phi, teeth)
    alpha = design.pivot_angles[teeth][None, :]
    x, _, _ = pin_tooth0(design, u)
    beta, db, _ = swing_angle(design, u)
    rc, r = design.distribution_radius, design.roller_radius
    o2_0 = np.array([rc, 0.0])
    n_h0 = pitch_normal(design, relative_tangent(design, u, "wg"), "wg")
    n_k0 = pitch_normal(design, relative_tangent(design, u, "ring"), "ring")
    O1 = rotate(x, alpha)
    O2 = rotate(np.broadcast_to(o2_0, x.shape), alpha)
    n_H = rotate(n_h0, alpha)
    n_K = rotate(n_k0, alpha)
    M = O1 - r * n_H
    N = O1 + r * n_K
    rod = O1 - O2
    v_pin = unit(perp(rod))
    v_ring = unit(perp(N))
    return MeshState(
        wg_angle=phi,
        teeth=teeth,
        phase=u,
        beta=beta,
        dbeta_du=db,
        O2=O2,
        O1=O1,
        M=M,
        N=N,
        n_H=n_H,
        n_K=n_K,
        OR=cross(O1, n_H),
        O2U=cross(rod, n_H),
        OT=cross(O1, n_K),
        O2V=cross(rod, n_K),
        pressure_angle_wg=np.arccos(np.clip(np.abs(dot(n_H, v_pin)), 0.0, 1.0)),
        pressure_angle_ring=np.arccos(np.clip(np.abs(dot(n_K, v_ring)), 0.0, 1.0)),
    )


SUMMARY_SAMPLES = 721  # phase samples over one lift for the pressure-angle ranges (0.25 deg steps of u)


def design_summary(design) -> dict:
    """Everything a designer checks about a drive, as plain numbers (lengths [mm], angles [deg]).

    Combines the validated dimensions, the derived tooth counts and angles, the undercut report of
    both profiles (:func:`swingdrive.geometry.profile_checks`), the undercut limit of the swing
    coefficient (:func:`swingdrive.geometry.undercut_limit`), the radial extent of the profiles
    and the pressure-angle ranges over the lift interval, where a tooth drives. The ring pressure
    angle is 90 deg at the dwell points (the normal is radial there and gives the ring no torque),
    so its useful figure is the minimum over the lift; its complement is the best transmission
    angle. Every tooth runs the same law, so tooth 0 stands for all.

    Returns
    -------
    dict
        Keys: the design parameters; ``movable_teeth``, ``ratio``, ``signed_ratio``,
        ``beta0_deg``, ``beta_max_deg``, ``swing_deg`` (full swing ``2 A``), ``pitch_radius_mm``,
        ``pin_radius_min_mm``, ``pin_radius_max_mm``, ``wg_profile_radius_min_mm``,
        ``wg_profile_radius_max_mm``, ``ring_profile_radius_min_mm``, ``ring_profile_radius_max_mm``,
        ``ring_min_curvature_radius_mm``, ``wg_min_curvature_radius_mm``,
        ``ring_undercut_margin_mm``, ``wg_undercut_margin_mm``, ``ring_undercut``, ``wg_undercut``,
        ``undercut``, ``undercut_limit_swing_coefficient_rad`` (ring; ``inf`` if none),
        ``swing_coefficient_margin_rad``, ``wg_pressure_angle_deg`` and
        ``ring_pressure_angle_deg`` (``[min, max]`` over the lift), ``ring_max_transmission_angle_deg``,
        ``warnings`` (list of str).
    """
    from swingdrive.geometry import actual_profile, pin_radius, profile_checks, undercut_limit

    checks = profile_checks(design)
    limit = undercut_limit(design, "ring")
    u = np.linspace(0.0, np.pi, SUMMARY_SAMPLES)
    state = mesh_state(design, u / design.waves, [0])
    wg_deg = np.degrees(state.pressure_angle_wg[:, 0])
    ring_deg = np.degrees(state.pressure_angle_ring[:, 0])
    beta_max = design.beta0 + 2.0 * design.swing_coefficient
    wg_r = np.linalg.norm(actual_profile(design, np.linspace(0.0, 2 * np.pi, 2048), "wg"), axis=-1)
    ring_r = np.linalg.norm(actual_profile(design, np.linspace(0.0, 2 * np.pi, 2048), "ring"), axis=-1)
    out = dict(design.to_dict())
    out.update(
        movable_teeth=design.movable_teeth,
        ratio=design.ratio,
        signed_ratio=design.signed_ratio,
        beta0_deg=float(np.degrees(design.beta0)),
        beta_max_deg=float(np.degrees(beta_max)),
        swing_deg=float(np.degrees(2.0 * design.swing_coefficient)),
        pitch_radius_mm=design.pitch_radius,
        pin_radius_min_mm=float(pin_radius(design, design.beta0)),
        pin_radius_max_mm=float(pin_radius(design, beta_max)),
        wg_profile_radius_min_mm=float(wg_r.min()),
        wg_profile_radius_max_mm=float(wg_r.max()),
        ring_profile_radius_min_mm=float(ring_r.min()),
        ring_profile_radius_max_mm=float(ring_r.max()),
        ring_min_curvature_radius_mm=checks.ring_min_curvature_radius_mm,
        wg_min_curvature_radius_mm=checks.wg_min_curvature_radius_mm,
        ring_undercut_margin_mm=checks.ring_undercut_margin_mm,
        wg_undercut_margin_mm=checks.wg_undercut_margin_mm,
        ring_undercut=checks.ring_undercut,
        wg_undercut=checks.wg_undercut,
        undercut=checks.undercut,
        undercut_limit_swing_coefficient_rad=limit,
        swing_coefficient_margin_rad=limit - design.swing_coefficient,
        wg_pressure_angle_deg=[float(wg_deg.min()), float(wg_deg.max())],
        ring_pressure_angle_deg=[float(ring_deg.min()), float(ring_deg.max())],
        ring_max_transmission_angle_deg=float(90.0 - ring_deg.min()),
        warnings=checks.messages(),
    )
    return out
