"""Exact TE: solve both contacts of every tooth on the true, perturbed geometry (MODEL.md sect. 6).

For tooth ``j`` at WG angle ``phi`` two contact problems are solved in turn, each by Newton's method
on two unknowns, vectorised over all angles and teeth at once (no per-point Python loop):

1. **Roller on the wave generator.** In the WG body frame the actual profile is
   ``S(v) = Q(v) - (r - w_H(psi(v))) n(v) + e_H`` (the nominal envelope, moved along its normal by
   the profile error and translated by the eccentricity). The pin of the perturbed rod
   ``O1(beta) = O2_j + dO2_j - (l + dl_j)(cos(alpha_j + beta), sin(alpha_j + beta))`` must sit at
   distance ``r`` from the profile along its normal: unknowns the profile parameter ``v`` and the
   swing ``beta``, equations ``(O1 - S(v)) . S'(v) = 0`` and ``|O1 - S(v)|^2 = r^2``.
2. **Roller on the ring.** In the ring body frame the actual profile of the space in contact is the
   nominal envelope ``P(v) + (r - e_delta) n(v)``, moved radially inward by ``R_k``, turned by
   ``-s P_k / rho_p`` and translated by ``e_K``; unknowns ``v`` and the ring angle ``eta``, the same
   two equations with the pin now known from step 1.

The tooth's TE is ``s (eta - phi / (s i))``. Derivatives of the profiles along ``v`` are central
finite differences with :data:`FD_STEP`; their truncation error only shifts the foot point along
the tangent, which changes the distance at second order, so the solution keeps ~1e-12 rad accuracy.
At the dwell points the ring equation degenerates (its derivative in ``eta`` is the moment arm
``OT``); the same mask as the first-order models applies, and points that fail to converge are
reported invalid, never returned as numbers.
"""

from __future__ import annotations

import numpy as np

from swingdrive.geometry import dot, perp, pitch_curve, pitch_normal, rotate, unit
from swingdrive.kinematics import mesh_state
from swingdrive.te.errors import ErrorSet
from swingdrive.te.first_order import ring_space, valid_mask

FD_STEP = 1e-5  # [rad of phase] central-difference step: truncation ~h^2 |S'''| ~ 1e-8 mm, round-off ~1e-10 mm
MAX_ITER = 40
TOL_V = 1e-8  # [rad] converged profile parameter: its round-off floor with FD_STEP is ~2e-11 and an
# error in v only slides the foot point along the tangent (second order in the distance)
TOL_Q = 1e-13  # [rad] converged swing / ring angle: 1e-13 rad = 2e-8 arcsec
MAX_V_STEP = 0.2  # [rad] damping: no Newton step moves the contact parameter further than this


def _nominal_envelope(design, v, member: str):
    """Pitch curve point and its outward normal at parameter ``v``."""
    curve, d1, _ = pitch_curve(design, v, member)
    return curve, pitch_normal(design, d1, member)


def _wg_surface(design, errors: ErrorSet, v):
    """Perturbed WG actual profile in its body frame at parameter ``v`` [rad]."""
    curve, n = _nominal_envelope(design, v, "wg")
    r = design.roller_radius
    base = curve - r * n
    if errors.wg_profile.is_zero:
        w = 0.0
    else:
        psi = np.mod(np.arctan2(base[..., 1], base[..., 0]), 2.0 * np.pi)
        w = errors.wg_profile(psi)[..., None]
    return base + w * n + errors.wg_ecc


def _ring_surface(design, errors: ErrorSet, v, tooth_rot, radial, pitch_rot):
    """Perturbed ring actual profile in its body frame at parameter ``v`` for the space in contact."""
    curve, n = _nominal_envelope(design, v, "ring")
    base = rotate(curve + (design.roller_radius - errors.ring_form) * n, tooth_rot)
    base = base - radial[..., None] * unit(base)
    return rotate(base, pitch_rot) + errors.ring_ecc


def _with_derivatives(surface, v, idx, h=FD_STEP):
    sm, s0, sp = surface(v - h, idx), surface(v, idx), surface(v + h, idx)
    return s0, (sp - sm) / (2.0 * h), (sp - 2.0 * s0 + sm) / (h * h)


def _solve_2x2(a11, a12, a21, a22, b1, b2):
    det = a11 * a22 - a12 * a21
    with np.errstate(divide="ignore", invalid="ignore"):
        x1 = (b1 * a22 - a12 * b2) / det
        x2 = (a11 * b2 - b1 * a21) / det
    return x1, x2


def _newton(surface, point, dpoint, r, v0, q0):
    """Solve ``(p(q) - S(v)).S'(v) = 0``, ``|p(q) - S(v)|^2 = r^2`` for ``(v, q)``, point by point.

    ``surface(v, idx)`` is the profile at parameter ``v`` for the points ``idx``, ``point(q, idx)``
    the roller centre in the member's body frame for the second unknown ``q`` and ``dpoint(q, p, idx)``
    its derivative. Only the points not yet converged are iterated, so a few points without a
    solution (a roller wedged at a dwell by added material) cost little. Returns ``v, q, converged``.
    """
    v, q = v0.copy(), q0.copy()
    done = np.zeros(v.shape, dtype=bool)
    act = np.arange(v.size)
    r2 = r * r
    for _ in range(MAX_ITER):
        va, qa = v[act], q[act]
        s, s1, s2 = _with_derivatives(surface, va, act)
        p = point(qa, act)
        dp = dpoint(qa, p, act)
        d = p - s
        g1 = dot(d, s1)
        g2 = dot(d, d) - r2
        j11 = -dot(s1, s1) + dot(d, s2)
        j12 = dot(dp, s1)
        j21 = -2.0 * dot(d, s1)
        j22 = 2.0 * dot(d, dp)
        dv, dq = _solve_2x2(j11, j12, j21, j22, -g1, -g2)
        bad = ~np.isfinite(dv) | ~np.isfinite(dq)
        dv = np.where(bad, 0.0, np.clip(dv, -MAX_V_STEP, MAX_V_STEP))
        dq = np.where(bad, 0.0, dq)
        v[act] = va + dv
        q[act] = qa + dq
        converged = (np.abs(dv) < TOL_V) & (np.abs(dq) < TOL_Q) & ~bad
        done[act[converged]] = True
        act = act[~converged]
        if act.size == 0:
            break
    return v, q, done


CHUNK_POINTS = 8192  # tooth-points solved together: keeps the ~40 work arrays in cache (measured ~2x
# faster than one pass over 216k points on a 2-core machine)


def exact_per_tooth(design, errors: ErrorSet, wg_angle, teeth):
    """Per-tooth TE [rad] by the exact contact solution.

    Parameters
    ----------
    design : Design
    errors : ErrorSet
    wg_angle : array_like [rad]
    teeth : array_like of int

    Returns
    -------
    te : ndarray (n_phi, n_teeth) [rad]; 0 where not valid
    valid : ndarray of bool: outside the dwell mask and converged
    state : MeshState of the ideal drive
    """
    state = mesh_state(design, wg_angle, teeth)
    teeth = state.teeth
    valid = valid_mask(design, state)
    ip, it = np.nonzero(valid)  # solve only outside the dwell mask: flat arrays over those points
    te = np.zeros(state.phase.shape)
    space_all = ring_space(design, state.phase, teeth)
    for start in range(0, ip.size, CHUNK_POINTS):
        cp, ct = ip[start : start + CHUNK_POINTS], it[start : start + CHUNK_POINTS]
        tooth = teeth[ct]
        eta, ok = _solve_points(design, errors, state.wg_angle[cp], state.phase[cp, ct], state.beta[cp, ct], tooth,
                                space_all[cp, ct])
        te[cp, ct] = np.where(ok, design.direction * (eta - state.wg_angle[cp] / design.signed_ratio), 0.0)
        valid[cp, ct] = ok
    return te, valid, state


def _solve_points(design, errors, phi, u, beta_nominal, tooth, space):
    """Both contacts for flat arrays of points; returns the ring angle [rad] and convergence."""
    s = design.direction
    r, l = design.roller_radius, design.rod_length
    rc = design.distribution_radius
    alpha = design.pivot_angles[tooth]
    # --- 1. roller on the wave generator: unknowns v (profile parameter), beta ------------------
    o2 = rc * np.stack([np.cos(alpha), np.sin(alpha)], -1) + errors.rod_ecc[tooth]
    length = l + errors.rod_length[tooth]

    def pin(beta, i):
        ang = alpha[i] + beta
        return o2[i] - length[i, None] * np.stack([np.cos(ang), np.sin(ang)], -1)

    _, beta, ok_wg = _newton(
        lambda v, i: _wg_surface(design, errors, v),
        lambda b, i: rotate(pin(b, i), -phi[i]),
        lambda b, p, i: rotate(perp(pin(b, i) - o2[i]), -phi[i]),
        r,
        u.copy(),
        beta_nominal.copy(),
    )
    o1 = pin(beta, slice(None))
    # --- 2. roller on the ring: unknowns v, eta ----------------------------------------------
    tooth_rot = 2.0 * np.pi * tooth / design.ring_teeth
    radial = errors.ring_radial[space]
    pitch_rot = -s * errors.ring_pitch[space] / design.pitch_radius
    _, eta, ok_k = _newton(
        lambda v, i: _ring_surface(design, errors, v, tooth_rot[i], radial[i], pitch_rot[i]),
        lambda e, i: rotate(o1[i], -e),
        lambda e, p, i: -perp(p),
        r,
        u.copy(),
        phi / design.signed_ratio,
    )
    return eta, ok_wg & ok_k
