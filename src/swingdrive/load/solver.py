"""Quasi-static equilibrium of the loaded drive (MODEL.md sect. 9).

The WG is held at ``phi``; the ring carries a transmitted torque ``T`` [N·m] (``T > 0`` drives the
ring forward against a resisting load). Each movable tooth is one rigid body (rod + roller) turning
about its pivot, with two contacts that push and never pull: ``M`` (roller on the WG) and ``N``
(roller on the ring). Friction is left out.

Small displacements about the kinematic position: rod rotation ``dbeta``, ring rotation
``dtheta`` (one for all teeth). With ``a = dO1/dbeta . n_H = O2U`` and ``b = dO1/dbeta . n_K = O2V``
(``dO1/dbeta = J (O1 - O2)``) the normal approaches (compression > 0) are

    c_H = -a dbeta,   c_K = b dbeta + OT_s (e - dtheta)

where ``OT_s = s OT`` is the ring moment arm in the sense of forward rotation (``s`` = +1 if the
ring turns with the WG) and ``e`` the tooth's kinematic TE (the ring angle at which it just
touches both members, from any model, TE sign: negative = ring behind). The rod's moment balance
about its pivot is ``P_H a = P_K b``, so ``P_H = rho P_K`` with ``rho = O2V / O2U`` (> 0 on a
valid drive: the WG pushes the roller out, the roller pushes the ring). Eliminating ``dbeta``,
the tooth's total approach ``s_j = c_K + rho c_H = g_j - OT_s dtheta`` with the *gap*
``g_j = OT_s e_j`` [mm] (interference > 0), and for a contact law ``c = C P^m`` per contact

    s_j = P_K^m (C_K + C_H rho^(1+m))       (m = 1 linear, m = 0.9 Palmgren)

which inverts in closed form: the tooth force is an explicit, increasing function of its approach.
The ring balance ``sum_j OT_s,j P_K,j(g_j - OT_s,j dtheta) = 1000 T`` [N·mm] is a monotone
(decreasing) function of ``dtheta``: it is solved per WG angle and torque by a safeguarded Newton
iteration inside a bracket, vectorised over all angles and torques at once. Teeth with
``OT_s > 0`` (the lift interval) carry forward torque, those with ``OT_s < 0`` reverse torque;
interference gives preload (forces at ``T = 0``), never a jam.

The gap stays finite at the dwell points where ``e`` does not: where the TE model masks a tooth
(``|OT|`` below 15 % of its maximum, or no exact contact) the gap is taken from the linear model
(:func:`linear_gap`), which needs no division by ``OT``.

Outputs per tooth: ring and WG contact forces [N], Hertz maximum pressures [MPa], half-widths
[mm] and relative radii ``R'`` [mm] (``R' = r (1 - r k)``, ``k`` the pitch-curve curvature,
positive where the profile is convex toward the roller: see :func:`relative_radius`); per angle
and torque: ``dtheta`` [rad], the WG input torque ``T_in = sum P_H OR`` [N·m] (``T_in i = T`` for
the error-free drive, whatever the law) and the tangent torsional stiffness
``K = -dT/d(dtheta) = sum OT_s^2 dP_K/ds`` [N·m/rad]. A structure stiffness (housing, shafts,
bearings) in series adds ``-T / K_s`` to ``dtheta``.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from swingdrive.exceptions import ConfigError
from swingdrive.geometry import dot, outward_curvature, rotate, unit
from swingdrive.kinematics import mesh_state
from swingdrive.load.spec import (
    PALMGREN_FORCE_EXP,
    LoadSpec,
    hertz_line_contact,
    palmgren_factor,
)

RAD_PER_ARCMIN = np.pi / 10800.0
from swingdrive.constants import MODELS, RAD_PER_ARCSEC  # noqa: E402

MAX_ITER = 200  # safeguarded Newton: ~6-10 iterations in practice, bisection fallback bounds the rest
TOL_REL = 1e-13  # relative torque residual at which a point counts as solved (round-off ~1e-15)
ARM_FLOOR = 1e-9  # |OT_s| [mm] below which a tooth gives the ring no torque (exactly at a dwell)


# --- geometry of each tooth -------------------------------------------------------------------


_RADIUS_CACHE: dict = {}
_RADIUS_CACHE_SIZE = 16  # (design, member, phases): the TE of each error group of one drive asks for the same


def relative_radius(design, u, member: str):
    """Relative radius ``R'`` [mm] of the roller and the actual profile of ``member`` at phase ``u``.

    It depends on the design and the phases only (not on the errors): the last few are kept and
    returned again, read-only (the per-group TE curves of the web page ask seven times).

    The actual profile is the offset of the pitch curve by ``r`` and shares its centre of
    curvature. With ``k`` the pitch-curve curvature, positive where the profile is convex toward
    the roller (toward the axis for the WG, away from it for the ring: a ring tooth tip), the
    profile radius is ``1/k - r`` and ``1/R' = 1/r + k / (1 - r k)``, i.e. ``R' = r (1 - r k)``:
    MODEL.md sect. 9's ``1/R' = 1/r + 1/(rho_p - r)`` (convex) and ``1/r - 1/(rho_p + r)``
    (concave) in one formula. ``R' <= 0`` would mean an undercut profile.
    """
    u_key = np.ascontiguousarray(u, dtype=float)
    key = (design, member, u_key.shape, hashlib.sha1(u_key.tobytes()).digest())
    hit = _RADIUS_CACHE.get(key)
    if hit is not None:
        return hit
    kappa = outward_curvature(design, u, member)  # > 0 where the pitch curve bends away from the axis
    k = -kappa if member == "wg" else kappa
    r = design.roller_radius
    out = r * (1.0 - r * k)
    out.flags.writeable = False
    if len(_RADIUS_CACHE) >= _RADIUS_CACHE_SIZE:
        _RADIUS_CACHE.pop(next(iter(_RADIUS_CACHE)), None)
    _RADIUS_CACHE[key] = out
    return out


_GAP_GEOMETRY: list = [None, None, None]  # [design, state, geometry] of the last call


def _gap_geometry(design, state):
    """The error-free part of :func:`linear_gap` (directions, WG body angle, ring space): it depends on
    the mesh state only, so the last one is kept (the TE of each error group shares one state)."""
    from swingdrive.te.first_order import ring_space

    d0, s0, g0 = _GAP_GEOMETRY
    if s0 is state and d0 == design:
        return g0
    phi = state.wg_angle[:, None]
    eta = phi / design.signed_ratio
    rho = state.O2V / state.O2U
    e_rod = unit(state.O1 - state.O2)
    n_h_body = rotate(state.n_H, -phi)
    n_k_body = rotate(state.n_K, -eta)
    m_body = rotate(state.M, -phi)
    psi = np.mod(np.arctan2(m_body[..., 1], m_body[..., 0]), 2.0 * np.pi)
    space = ring_space(design, state.phase, state.teeth)
    g = (rho, e_rod, n_h_body, n_k_body, psi, space)
    _GAP_GEOMETRY[:] = [design, state, g]
    return g


def linear_gap(design, errors, state):
    """Gap ``g_j = OT_s e_j`` [mm] of every tooth from the linear model, finite at the dwell points.

    From the linearised contact conditions (:mod:`swingdrive.te.first_order`):
    ``g = rho (n_H.e_H + w_H - n_H.dO2 - dl e_rod.n_H) + n_K.dO2 + dl e_rod.n_K - n_K.e_K + e_delta
    + R_k e_r.n_K + s OT P_k / rho_p`` with ``rho = O2V / O2U`` (the eccentricities taken in their
    body frames), i.e. ``OT_s`` times the linear model's TE wherever that is defined.
    """
    s = design.direction
    t = state.teeth
    rho, e_rod, n_h_body, n_k_body, psi, space = _gap_geometry(design, state)
    d_o2 = errors.rod_ecc[t][None, :, :]
    dl = errors.rod_length[t][None, :]
    wg_side = dot(n_h_body, errors.wg_ecc) + errors.wg_profile(psi) - dot(state.n_H, d_o2) - dl * dot(e_rod, state.n_H)
    ring_side = dot(state.n_K, d_o2) + dl * dot(e_rod, state.n_K) - dot(n_k_body, errors.ring_ecc) + errors.ring_form
    ring_side = ring_side + errors.ring_radial[space] * dot(unit(state.N), state.n_K)
    ring_side = ring_side + s * state.OT * errors.ring_pitch[space] / design.pitch_radius
    return rho * wg_side + ring_side


@dataclass(frozen=True)
class ToothSet:
    """What the equilibrium needs of every tooth at every WG angle; arrays ``(n_phi, n_teeth)``.

    Attributes
    ----------
    wg_angle : ndarray (n_phi,) [rad]
    teeth : ndarray (n_teeth,)
    arm : ndarray [mm]: ``OT_s = s OT``, ring moment arm in the forward sense
    arm_wg : ndarray [mm]: ``OR``, WG moment arm
    rho : ndarray [-]: ``P_H / P_K = O2V / O2U``
    gap : ndarray [mm]: ``g = OT_s e`` (interference > 0)
    compliance : ndarray: ``C`` of ``s = C P_K^m`` [mm / N^m]
    exponent : float: ``m``
    radius_wg, radius_ring : ndarray [mm]: relative radii ``R'``
    kinematic_te : ndarray [rad]: per-tooth kinematic TE ``e`` (``gap / arm``; 0 at an exact dwell)
    """

    wg_angle: np.ndarray
    teeth: np.ndarray
    arm: np.ndarray
    arm_wg: np.ndarray
    rho: np.ndarray
    gap: np.ndarray
    compliance: np.ndarray
    exponent: float
    radius_wg: np.ndarray
    radius_ring: np.ndarray
    kinematic_te: np.ndarray


def contact_compliance(load: LoadSpec, rho):
    """``(C, m)`` of the tooth law ``s = C P_K^m`` for both contacts in series through the rod.

    Per contact ``c = c_X P^m``: ``linear`` ``c_X = 1/k``, ``m = 1``; ``hertz`` Palmgren's
    ``c_X = 3.84e-5 / b^0.8 (E*_steel/E*_X)^0.9``, ``m = 0.9``. With ``P_H = rho P_K``:
    ``s = c_K + rho c_H = P_K^m (c_K + c_H rho^(1+m))``.

    Parameters
    ----------
    load : LoadSpec
        Contact law, face width ``b`` [mm], materials ([GPa], [-]) or ``contact_stiffness`` ``k`` [N/mm].
    rho : array_like
        Force ratio ``P_H / P_K = O2V / O2U`` of each tooth [-].

    Returns
    -------
    C : ndarray
        Compliance of the tooth [mm/N^m] (``linear``: [mm/N]).
    m : float
        Force exponent [-]: 1 (``linear``) or 0.9 (``hertz``, Palmgren).
    """
    if load.contact_law == "linear":
        c_k = c_h = 1.0 / load.contact_stiffness
        m = 1.0
    else:
        c_k = palmgren_factor(load.face_width, load.e_star("ring"))
        c_h = palmgren_factor(load.face_width, load.e_star("wg"))
        m = PALMGREN_FORCE_EXP
    return c_k + c_h * np.abs(rho) ** (1.0 + m), m


def tooth_set(design, load: LoadSpec, wg_angle, errors=None, model: str = "exact") -> ToothSet:
    """Mesh geometry, gaps and contact compliances of all teeth at the WG angles ``wg_angle`` [rad].

    ``errors`` (an :class:`~swingdrive.te.errors.ErrorSet`, default none) enter through each
    tooth's kinematic TE from ``model`` (``"exact"``, ``"linear"`` or ``"paper"``); where that
    model masks a tooth the gap comes from :func:`linear_gap`.
    """
    from swingdrive.te.per_tooth import per_tooth_te

    if model not in MODELS:
        raise ConfigError(f"model={model!r}: choose one of {', '.join(MODELS)}")
    phi = np.atleast_1d(np.asarray(wg_angle, dtype=float))
    if phi.ndim != 1 or not np.all(np.isfinite(phi)):
        raise ConfigError("wg_angle: must be a 1-D array of finite angles [rad]")
    teeth = np.arange(design.movable_teeth)
    if errors is None:
        return tooth_set_from_te(design, load, mesh_state(design, phi, teeth))
    pt, pv, state = per_tooth_te(design, errors, phi, teeth, model)
    return tooth_set_from_te(design, load, state, pt, pv, errors)


def tooth_set_from_te(design, load: LoadSpec, state, per_tooth=None, valid=None, errors=None) -> ToothSet:
    """:class:`ToothSet` from an ideal mesh state of all teeth and per-tooth kinematic TE [rad].

    ``per_tooth`` and ``valid`` as :func:`swingdrive.te.per_tooth.per_tooth_te` returns them (``None``:
    the error-free drive); where ``valid`` is False the gap comes from :func:`linear_gap`.
    """
    arm = design.direction * state.OT
    arm = np.where(np.abs(arm) < ARM_FLOOR, 0.0, arm)  # exactly at a dwell: round-off, no torque
    if per_tooth is None:
        gap = np.zeros(arm.shape)
    else:
        gap = np.where(valid, arm * per_tooth, linear_gap(design, errors, state) if not valid.all() else 0.0)
    rho = state.O2V / state.O2U
    comp, m = contact_compliance(load, rho)
    u = state.phase
    with np.errstate(divide="ignore", invalid="ignore"):
        e = np.where(np.abs(arm) > ARM_FLOOR, gap / np.where(arm != 0, arm, 1.0), 0.0)
    return ToothSet(state.wg_angle, state.teeth, arm, state.OR, rho, gap, comp, m,
                    relative_radius(design, u, "wg"), relative_radius(design, u, "ring"), e)


def tangent_weights(ts: ToothSet, load: LoadSpec, torque: float):
    """Normalised tangent stiffnesses ``w_j = k_j / sum k`` (n_phi, n_teeth) at ``torque`` [N·m], and ``dtheta``.

    Linearised about the equilibrium of ``ts`` at ``torque``, a change ``dg_j`` of the gaps moves
    the ring by ``ddtheta = sum_j (OT_s,j P'_j dg_j) / sum_j k_j`` with ``k_j = OT_s,j^2 P'_j``,
    i.e. by the stiffness-weighted mean of the per-tooth TE changes ``dg_j / OT_s,j`` over the
    loaded teeth. Returns ``w`` and the equilibrium ``dtheta`` [rad] (n_phi,).
    """
    sol = solve_tooth_set(ts, load, [torque])
    _, dp = contact_forces(ts, sol.mesh_dtheta)
    k = ts.arm**2 * dp[:, 0, :]
    total = k.sum(-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.where(total > 0, k / np.where(total > 0, total, 1.0), 0.0)
    return w, sol.dtheta[:, 0]


def linearised_loaded_te(design, errors, wg_angle, model: str = "linear", load: LoadSpec | None = None):
    """The loaded TE of ``errors`` to first order about the error-free equilibrium at ``load.torque``.

    ``sum_j w_j e_j`` with ``w`` the normalised tangent stiffnesses (:func:`tangent_weights`) and
    ``e_j = g_j / OT_s,j`` each tooth's kinematic TE (gaps from the linear model where ``model``
    masks a tooth). The error-free wind-up is left out: this is the TE the errors add. It is
    what the fast Monte Carlo's influence matrix computes (:func:`swingdrive.te.api.influence_matrix`).

    Returns
    -------
    te : ndarray (n_phi,) [rad]; valid : ndarray of bool (some tooth carries)
    """
    from swingdrive.te.per_tooth import per_tooth_te

    load = LoadSpec() if load is None else load
    phi = np.atleast_1d(np.asarray(wg_angle, dtype=float))
    pt, pv, state = per_tooth_te(design, errors, phi, np.arange(design.movable_teeth), model)
    w, _ = tangent_weights(tooth_set_from_te(design, load, state), load, float(load.torque))
    ts = tooth_set_from_te(design, load, state, pt, pv, errors)
    valid = w.sum(axis=1) > 0
    return np.where(valid, (w * ts.kinematic_te).sum(axis=1), 0.0), valid


# --- equilibrium --------------------------------------------------------------------------------


def contact_forces(ts: ToothSet, dtheta):
    """Ring contact force [N] and its derivative in the approach [N/mm] for ``dtheta[..., None]``."""
    s = ts.gap[:, None, :] - ts.arm[:, None, :] * dtheta[..., None]
    sp = np.maximum(s, 0.0)
    n = 1.0 / ts.exponent
    p = (sp / ts.compliance[:, None, :]) ** n
    with np.errstate(divide="ignore", invalid="ignore"):
        dp = np.where(sp > 0.0, n * p / np.where(sp > 0.0, sp, 1.0), 0.0)
    return p, dp


def _torque(ts: ToothSet, dtheta):
    """Ring torque [N·mm] the teeth exert at ring deviation ``dtheta`` (n_phi, n_T), and ``-d/d dtheta``."""
    p, dp = contact_forces(ts, dtheta)
    arm = ts.arm[:, None, :]
    return (arm * p).sum(-1), (arm**2 * dp).sum(-1)


def _torque_rows(ts: ToothSet, rows, dtheta, internal: bool = False):
    """Ring torque [N·mm] and ``-dF/d dtheta`` for flat pairs: row indices ``rows`` and deviations ``dtheta`` (m,).

    ``internal=True`` also returns ``sum |OT_s P|`` [N·mm], the scale of the sum's round-off."""
    arm = ts.arm[rows]
    sp = np.maximum(ts.gap[rows] - arm * dtheta[:, None], 0.0)
    n = 1.0 / ts.exponent
    if internal and n > 1.0:
        # one power, no division: q = (s/C)^(n-1) / C, so P = s q and dP/ds = n q (0 where s = 0, as n > 1)
        c = ts.compliance[rows]
        q = (sp / c) ** (n - 1.0) / c
        ap = arm * sp * q
        return ap.sum(-1), (arm * arm * n * q).sum(-1), np.abs(ap).sum(-1)
    if n == 1.0:
        p = sp / ts.compliance[rows]
        dp = np.where(sp > 0.0, 1.0 / ts.compliance[rows], 0.0)
    else:
        p = (sp / ts.compliance[rows]) ** n
        with np.errstate(divide="ignore", invalid="ignore"):
            dp = np.where(sp > 0.0, n * p / np.where(sp > 0.0, sp, 1.0), 0.0)
    ap = arm * p
    if internal:
        return ap.sum(-1), (arm * arm * dp).sum(-1), np.abs(ap).sum(-1)
    return ap.sum(-1), (arm * arm * dp).sum(-1)


def _solve(ts: ToothSet, target, x0=None, width0=None):
    """``dtheta`` [rad] (n_phi, n_T) with ``_torque = target`` [N·mm] (n_phi, n_T) and a converged flag.

    ``x0`` and ``width0`` (n_phi, n_T) [rad], optional: a starting point and half-width of the first
    bracket (a warm start, e.g. the linearisation about the error-free state). The bracket is
    widened until it holds the root, so a poor guess costs iterations, never the answer: the root
    is unique wherever a tooth carries, and the result agrees with the cold start to the solver's
    tolerance.
    """
    if x0 is not None:
        return _warm_newton(ts, target, np.asarray(x0, dtype=float) * np.ones_like(target),
                            np.asarray(width0, dtype=float) * np.ones_like(target))
    e = ts.kinematic_te
    big = np.abs(ts.arm) > 0.05 * np.abs(ts.arm).max()
    n_big = big.sum(axis=1)
    centre = np.where(n_big > 0, np.where(big, e, 0.0).sum(axis=1) / np.maximum(n_big, 1), 0.0)
    centre = centre[:, None] * np.ones_like(target)
    # a width from the linear stiffness of a unit approach: the angle at which one well-placed tooth
    # alone would carry the target, bounded below so that zero torque still has a bracket
    arm_max = np.maximum(np.abs(ts.arm).max(axis=1)[:, None], ARM_FLOOR)
    spread = np.where(big, np.abs(e - centre[:, :1]), 0.0).max(axis=1)[:, None]
    c_min = ts.compliance.min(axis=1)[:, None]
    width = spread + (c_min * (np.abs(target) / arm_max + 1e-6) ** ts.exponent) / arm_max + 1e-12
    return _bracketed_newton(ts, target, centre, width)


def _bracketed_newton(ts: ToothSet, target, centre, width):
    """The safeguarded Newton iteration of :func:`_solve` from the bracket ``centre +- width`` [rad]."""
    arm_max = np.maximum(np.abs(ts.arm).max(axis=1)[:, None], ARM_FLOOR)
    lo = centre - width
    hi = centre + width
    # a torque of one sign needs a tooth with a moment arm of that sign (one tooth in return cannot
    # drive the ring forward); such points have no equilibrium and are returned unsolved (NaN)
    feasible, target = _feasible_targets(ts, target)
    # from here on flat over (row, torque) pairs, iterating only the pairs not yet solved
    n_phi, n_t = target.shape
    rows = np.repeat(np.arange(n_phi), n_t)
    tgt, lo, hi = target.ravel(), lo.ravel().copy(), hi.ravel().copy()
    act = np.arange(tgt.size)
    for _ in range(200):  # expand until F(lo) >= target >= F(hi) (F decreasing)
        r = rows[act]
        f_lo, _ = _torque_rows(ts, r, lo[act])
        f_hi, _ = _torque_rows(ts, r, hi[act])
        bad_lo, bad_hi = f_lo < tgt[act], f_hi > tgt[act]
        bad = bad_lo | bad_hi
        if not bad.any():
            break
        w = hi[act] - lo[act]
        lo[act] = np.where(bad_lo, lo[act] - 2.0 * w, lo[act])
        hi[act] = np.where(bad_hi, hi[act] + 2.0 * w, hi[act])
        act = act[bad]
    x = 0.5 * (lo + hi)
    scale = np.maximum(np.abs(tgt), 1e-9 * arm_max[rows, 0])
    done = np.zeros(tgt.size, dtype=bool)
    act = np.arange(tgt.size)
    for _ in range(MAX_ITER):
        xa = x[act]
        f, k = _torque_rows(ts, rows[act], xa)
        res = f - tgt[act]
        conv = np.abs(res) <= TOL_REL * scale[act] + 1e-14
        la, ha, newton, ok = _bracket_and_newton(xa, res, k, lo, hi, act)
        xn = np.where(conv, xa, np.where(ok, newton, 0.5 * (la + ha)))
        # an exhausted bracket (zero-torque interval, round-off) is solved
        conv = conv | (ha - la <= 4e-16 * np.maximum(np.abs(xn), 1e-6))
        x[act] = xn
        done[act[conv]] = True
        act = act[~conv]
        if act.size == 0:
            break
    x, done = x.reshape(n_phi, n_t), done.reshape(n_phi, n_t)
    return np.where(feasible, x, np.nan), done & feasible


def _bracket_and_newton(xa, res, k, lo, hi, act):
    """One step of both solvers at the active pairs ``act``: the bracket ``[lo, hi]`` tightened in place
    by the residual's sign (``F`` decreasing: ``res > 0`` puts the root above ``xa``) and the Newton
    step [rad]. Returns the new bracket ends, the Newton iterate and whether it lies inside."""
    la = np.where(res > 0, xa, lo[act])
    ha = np.where(res < 0, xa, hi[act])
    lo[act], hi[act] = la, ha
    with np.errstate(divide="ignore", invalid="ignore"):
        newton = xa + res / k
    ok = (k > 0) & (newton > la) & (newton < ha)
    return la, ha, newton, ok


def _feasible_targets(ts: ToothSet, target):
    """Which ``(row, torque)`` pairs have a tooth that can carry the torque's sign (``OT_s`` of that
    sign), and the targets with the infeasible ones set to 0 so that the iteration stays finite there."""
    feasible = np.where(target > 0, (ts.arm > 0).any(1)[:, None], True) & np.where(
        target < 0, (ts.arm < 0).any(1)[:, None], True)
    return feasible, np.where(feasible, target, 0.0)


def _warm_newton(ts: ToothSet, target, x0, step0):
    """Safeguarded Newton from a good guess ``x0`` [rad], the bracket built as it goes.

    No bracket is evaluated up front: every iterate's residual tightens one end (``F`` decreasing);
    a Newton step that leaves the bracket (or a flat ``F``, no tooth touching) is replaced by
    bisection once both ends are known, else by a step of ``step0`` doubling each time toward the
    root. Converged when the residual is round-off: ``TOL_REL`` times the larger of the target and
    the internal torque ``sum |OT_s P|`` (a preloaded drive at zero torque balances tooth torques of
    ~1e5 N·mm against each other, whose sum cannot be known better than that), or when the bracket
    is exhausted.
    """
    feasible, target = _feasible_targets(ts, target)
    n_phi, n_t = target.shape
    rows = np.repeat(np.arange(n_phi), n_t)
    tgt, x, step = target.ravel(), x0.ravel().copy(), np.abs(step0.ravel()) + 1e-12
    lo = np.full(tgt.size, -np.inf)
    hi = np.full(tgt.size, np.inf)
    done = np.zeros(tgt.size, dtype=bool)
    act = np.arange(tgt.size)
    for _ in range(MAX_ITER):
        xa = x[act]
        # while every pair is active and there is one torque per row, the rows are all of ts: views, no gather
        r_act = slice(None) if (n_t == 1 and act.size == tgt.size) else rows[act]
        f, k, f_abs = _torque_rows(ts, r_act, xa, internal=True)
        res = f - tgt[act]
        conv = np.abs(res) <= TOL_REL * np.maximum(np.abs(tgt[act]), f_abs) + 1e-14
        la, ha, newton, ok = _bracket_and_newton(xa, res, k, lo, hi, act)
        both = np.isfinite(la) & np.isfinite(ha)
        st = step[act]
        walk = np.where(res > 0, xa + st, xa - st)
        mid = 0.5 * (np.where(both, la, 0.0) + np.where(both, ha, 0.0))
        xn = np.where(conv, xa, np.where(ok, newton, np.where(both, mid, walk)))
        step[act] = np.where(ok | both, st, 2.0 * st)
        conv = conv | (both & (ha - la <= 4e-16 * np.maximum(np.abs(xn), 1e-6)))
        x[act] = xn
        done[act[conv]] = True
        act = act[~conv]
        if act.size == 0:
            break
    x, done = x.reshape(n_phi, n_t), done.reshape(n_phi, n_t)
    return np.where(feasible, x, np.nan), done & feasible


@dataclass
class LoadSolution:
    """Equilibrium of the loaded drive over WG angles and torques.

    Arrays are ``(n_phi, n_T)`` per point or ``(n_phi, n_T, n_teeth)`` per tooth.

    Attributes
    ----------
    wg_angle : ndarray (n_phi,) [rad]
    torque : ndarray (n_T,) [N·m]: transmitted torque, > 0 drives the ring forward
    dtheta : ndarray [rad]: ring deviation, signed as TE (negative = ring behind); includes the
        structure's wind-up when ``structure_stiffness`` is given
    mesh_dtheta : ndarray [rad]: the mesh's share of ``dtheta``
    force_ring, force_wg : ndarray [N]: normal contact forces per tooth (0 = unloaded)
    pressure_ring, pressure_wg : ndarray [MPa]: Hertz maximum pressures ``p0``
    half_width_ring, half_width_wg : ndarray [mm]: Hertz half-widths ``a``
    radius_ring, radius_wg : ndarray (n_phi, n_teeth) [mm]: relative radii ``R'``
    input_torque : ndarray [N·m]: torque on the WG
    stiffness : ndarray [N·m/rad]: tangent torsional stiffness ``-dT/d(dtheta)``
    loaded : ndarray of bool: per tooth, approach > 0
    converged : ndarray of bool
    teeth : ndarray (n_teeth,)
    kinematic_te : ndarray (n_phi, n_teeth) [rad]: per-tooth kinematic TE used
    """

    wg_angle: np.ndarray
    torque: np.ndarray
    dtheta: np.ndarray
    mesh_dtheta: np.ndarray
    force_ring: np.ndarray
    force_wg: np.ndarray
    pressure_ring: np.ndarray
    pressure_wg: np.ndarray
    half_width_ring: np.ndarray
    half_width_wg: np.ndarray
    radius_ring: np.ndarray
    radius_wg: np.ndarray
    input_torque: np.ndarray
    stiffness: np.ndarray
    loaded: np.ndarray
    converged: np.ndarray
    teeth: np.ndarray
    kinematic_te: np.ndarray
    arm: np.ndarray

    @property
    def dtheta_arcsec(self):
        """Ring deviation ``dtheta`` [arcsec] (TE sign: negative = ring behind), same shape as ``dtheta``."""
        return self.dtheta / RAD_PER_ARCSEC

    @property
    def stiffness_Nm_per_arcmin(self):
        """Tangent torsional stiffness ``-dT/d(dtheta)`` [N·m/arcmin] (``stiffness`` is in [N·m/rad])."""
        return self.stiffness * RAD_PER_ARCMIN

    @property
    def teeth_loaded(self):
        """Number of teeth carrying load (n_phi, n_T)."""
        return self.loaded.sum(-1)


def _check_torque(torque):
    t = np.atleast_1d(np.asarray(torque, dtype=float))
    if t.ndim != 1 or not np.all(np.isfinite(t)):
        raise ConfigError(f"torque={np.asarray(torque).ravel()[:4]!r}: must be finite numbers [N·m]")
    return t


def solve_tooth_set(ts: ToothSet, load: LoadSpec, torque, pressures: bool = True, x0=None,
                    width0=None) -> LoadSolution:
    """Equilibrium for a prepared :class:`ToothSet` at torques ``torque`` [N·m] (1-D).

    ``pressures=False`` skips the Hertz pressures and half-widths (returned as zeros): the Monte
    Carlo needs only forces and angles. ``x0``, ``width0`` (n_phi, n_T) [rad]: an optional warm
    start of the mesh deviation and the half-width of its first bracket (:func:`_solve`).
    """
    t = _check_torque(torque)
    target = np.broadcast_to(1000.0 * t[None, :], (len(ts.wg_angle), len(t))).copy()
    x, conv = _solve(ts, target, x0, width0)
    p, dp = contact_forces(ts, x)
    arm = ts.arm[:, None, :]
    k_mesh = (arm**2 * dp).sum(-1) / 1000.0  # [N·m/rad]
    pw = ts.rho[:, None, :] * p
    e_ring = load.e_star("ring")
    e_wg = load.e_star("wg")
    if pressures:
        p0_k, a_k = hertz_line_contact(p, ts.radius_ring[:, None, :], load.face_width, e_ring)
        p0_h, a_h = hertz_line_contact(pw, ts.radius_wg[:, None, :], load.face_width, e_wg)
    else:
        p0_k = a_k = p0_h = a_h = np.zeros_like(p)
    t_in = (pw * ts.arm_wg[:, None, :]).sum(-1) / 1000.0
    if load.structure_stiffness is not None:
        ks = load.structure_stiffness / RAD_PER_ARCMIN  # [N·m/rad]
        dtheta = x - t[None, :] / ks
        with np.errstate(divide="ignore"):
            stiff = np.where(k_mesh > 0, 1.0 / (1.0 / np.where(k_mesh > 0, k_mesh, 1.0) + 1.0 / ks), 0.0)
    else:
        dtheta, stiff = x, k_mesh
    return LoadSolution(ts.wg_angle, t, dtheta, x, p, pw, p0_k, p0_h, a_k, a_h, ts.radius_ring, ts.radius_wg,
                        t_in, stiff, (ts.gap[:, None, :] - arm * x[..., None]) > 0.0, conv, ts.teeth,
                        ts.kinematic_te, ts.arm)


def solve_load(design, load: LoadSpec, wg_angle, torque, errors=None, model: str = "exact") -> LoadSolution:
    """Quasi-static equilibrium of the drive under a transmitted torque (MODEL.md sect. 9).

    Parameters
    ----------
    design : Design
    load : LoadSpec
        Contact law, materials, face width, structure stiffness.
    wg_angle : array_like
        WG angles ``phi`` [rad] (1-D).
    torque : float or array_like
        Transmitted torques ``T`` [N·m] (1-D); ``T > 0`` drives the ring forward.
    errors : ErrorSet, optional
        Component errors (default none).
    model : {"exact", "linear", "paper"}
        Model of each tooth's kinematic TE.

    Returns
    -------
    LoadSolution
        Arrays ``(n_phi, n_T[, n_teeth])``.
    """
    return solve_tooth_set(tooth_set(design, load, wg_angle, errors, model), load, torque)


def zero_torque_interval(ts: ToothSet):
    """Ends ``(lo, hi)`` [rad] of the ring deviations at which no tooth gives the ring torque, (n_phi,).

    A forward tooth (``OT_s > 0``) is unloaded for ``dtheta >= e_j``, a reverse tooth
    (``OT_s < 0``) for ``dtheta <= e_j``. The interval ``[max_fwd e, min_rev e]`` is the free play;
    where it is empty (``lo > hi``) the drive is preloaded and the backlash is 0.
    """
    fwd = ts.arm > ARM_FLOOR
    rev = ts.arm < -ARM_FLOOR
    lo = np.where(fwd, ts.kinematic_te, -np.inf).max(axis=1)
    hi = np.where(rev, ts.kinematic_te, np.inf).min(axis=1)
    return lo, hi
