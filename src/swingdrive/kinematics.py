"""Kinematics of the ideal drive: contact points, normals, moment arms and instantaneous ratios.

For every tooth ``j`` and WG angle ``phi`` this module gives the mesh state of MODEL.md sect. 4:
the pin ``O1``, the contact points ``M`` (wave generator) and ``N`` (ring), the unit normals
``n_H`` (from ``M`` to ``O1``) and ``n_K`` (from ``O1`` to ``N``), the signed moment arms

    OR  = O1 x n_H,   O2U = (O1 - O2) x n_H,   OT = O1 x n_K,   O2V = (O1 - O2) x n_K

(2-D cross products; Wei 2020, eqs 19-22 give their magnitudes) and the instantaneous ratios
``i_H = O2U / OR`` and ``i_K = OT / O2V`` (Wei 2020, eqs 23-24). The signed version follows from
equal normal velocities at each contact: ``omega_H OR = omega_B O2U`` and
``omega_B O2V = omega_K OT``, hence ``i_H i_K = omega_H / omega_K = s i`` at every point where the
moment arms ``OR`` and ``OT`` do not vanish. They vanish at the dwell points ``u = 0, pi``, where
the normals pass through the axis and ``i_H``, ``i_K`` are infinite or zero: the ratios are
returned as ``inf``/``nan``-free values with ``dwell`` flags, and callers mask them.

Pressure angles are the angles between the contact normal and the velocity of the driven point:
the pin ``O1`` (velocity along ``J (O1 - O2)``) at the WG mesh, the ring point ``N`` (velocity along
``J N``) at the ring mesh. ``gamma_1`` of Wei 2020, eqs 13-14 is the ring-mesh pressure angle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swingdrive.geometry import cross, dot, outward_normal, perp, pin_tooth0, relative_tangent, rotate, swing_angle, unit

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
        return is_lift(self.phase)

    @property
    def dwell(self):
        """Points where a moment arm vanishes and the instantaneous ratios are undefined."""
        return (np.abs(self.OR) < DWELL_TOL) | (np.abs(self.OT) < DWELL_TOL)

    @property
    def i_H(self):
        """First-stage instantaneous ratio ``O2U / OR`` (Wei 2020, eq. 23); ``nan`` at dwell points."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.dwell, np.nan, self.O2U / self.OR)

    @property
    def i_K(self):
        """Second-stage instantaneous ratio ``OT / O2V`` (Wei 2020, eq. 24); ``nan`` at dwell points."""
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
    n_h0 = outward_normal(relative_tangent(design, u, "wg"), x)
    n_k0 = outward_normal(relative_tangent(design, u, "ring"), x)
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
