"""Datasheet figures of the loaded drive (MODEL.md sect. 9; definitions as GB/T 40731 states them).

A precision reducer is bought on a few figures measured on a torsion rig with the input locked:

- the **torque--angle curve** from ``-T_R`` to ``+T_R`` (``T_R`` the rated torque): here the ring's
  wind-up against the load, ``angle = -dtheta`` [arcmin] (positive with positive torque), averaged
  over the WG positions (a rig test locks the input at one position; the per-position curves are
  kept too);
- **lost motion**: the angle between the curve's points at ``+3 %`` and ``-3 %`` of ``T_R``;
- **torsional rigidity**: the secant slope between 50 % and 100 % of ``T_R`` [N·m/arcmin], the mean
  of the forward and reverse branches;
- **backlash**: the width of the zero-torque interval (0 when preloaded);
- **preload**: the largest contact force at zero torque [N];
- **loaded TE**: ``dtheta(phi, T)`` over a ring revolution at the working torque, its mean (the
  wind-up) and its peak-to-peak ripple reported apart;
- **load sharing**: how many teeth carry, and each tooth's share of the torque over the cycle;
- **maximum Hertz pressure** over a revolution at the WG and at the ring contacts [MPa];
- **torque capacity**: the largest forward torque whose maximum ``p0`` over the positions stays
  within the allowable pressure.

Without friction the curve has no hysteresis beyond the backlash: loading and unloading follow it.
The lost-motion figure is per position; the datasheet gives the largest over the positions.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from swingdrive.exceptions import ConfigError
from swingdrive.load.solver import (
    RAD_PER_ARCMIN,
    RAD_PER_ARCSEC,
    LoadSolution,
    solve_tooth_set,
    tooth_set,
    zero_torque_interval,
)
from swingdrive.load.spec import LoadSpec
from swingdrive.validation import require_integer

LOST_MOTION_FRACTION = 0.03  # +/-3 % of the rated torque (GB/T 40731, reducer makers' datasheets)
RIGIDITY_FRACTIONS = (0.5, 1.0)  # secant between 50 % and 100 % of the rated torque
DEFAULT_POSITIONS = 36
DEFAULT_TE_STEP_DEG = 1.0  # WG step of the loaded TE over a ring revolution: ~36 points per mesh period
CAPACITY_SECTIONS = 8  # torques tried at once per refinement of the capacity bracket
CAPACITY_REL_TOL = 1e-9  # relative precision of the torque capacity


def datasheet_positions(design, n: int = DEFAULT_POSITIONS) -> np.ndarray:
    """``n`` WG angles [rad] that visit the whole ring revolution and every mesh phase.

    Position ``k`` is ``k (2 pi i + 2 pi / Zb) / n``: over the ``n`` positions the ring turns once
    (so every ring space and rod is seen) while the mesh advances by one tooth pitch (so the load
    sharing is sampled at ``n`` phases, not at the few that plain ring-revolution steps alias to).
    """
    require_integer(n, "positions")
    span = 2.0 * np.pi * design.ratio + 2.0 * np.pi / design.movable_teeth
    return np.arange(n) * span / n


def _max_pressure(sol: LoadSolution):
    """Largest ``p0`` over teeth and contacts per point (n_phi, n_T) [MPa]."""
    return np.maximum(sol.pressure_ring.max(-1), sol.pressure_wg.max(-1))


def _capacity_from_set(ts, load: LoadSpec) -> float:
    """Torque capacity [N·m] on the positions of a prepared tooth set (forward torque)."""
    allow = load.allowable_pressure
    if np.all(ts.gap == 0.0):
        # error-free: every force is proportional to T (the law is a power law and every gap is 0),
        # so p0 ~ sqrt(T) and one solve gives the capacity exactly
        ref = 1.0
        pmax = _max_pressure(solve_tooth_set(ts, load, [ref])).max()
        return float(ref * (allow / pmax) ** 2)
    p_zero = _max_pressure(solve_tooth_set(ts, load, [0.0])).max()
    if p_zero > allow:
        return 0.0
    lo, hi = 0.0, 1.0
    while _max_pressure(solve_tooth_set(ts, load, [hi])).max() <= allow:
        lo, hi = hi, hi * 4.0
        if hi > 1e12:
            return float("inf")
    while hi - lo > CAPACITY_REL_TOL * hi:
        trial = np.linspace(lo, hi, CAPACITY_SECTIONS + 2)[1:-1]
        over = _max_pressure(solve_tooth_set(ts, load, trial)).max(axis=0) > allow
        first = int(np.argmax(over)) if over.any() else len(trial)
        lo = trial[first - 1] if first > 0 else lo
        hi = trial[first] if first < len(trial) else hi
    return float(lo)


def torque_capacity(design, load: LoadSpec, errors=None, model: str = "exact", wg_angle=None) -> float:
    """Largest forward torque [N·m] whose maximum Hertz pressure stays within ``allowable_pressure``.

    Searched over the WG angles ``wg_angle`` [rad] (default :func:`datasheet_positions`), both
    contacts of every tooth. Returns 0 if the preload alone exceeds the allowable pressure.
    """
    phi = datasheet_positions(design) if wg_angle is None else wg_angle
    return _capacity_from_set(tooth_set(design, load, phi, errors, model), load)


@dataclass
class TorqueAngleCurve:
    """Torque--angle curve: ``torque_Nm`` and the ring's wind-up ``angle_arcmin`` (= -dtheta) [arcmin].

    At zero torque a drive with backlash has two points, the ends of the free play.
    """

    torque_Nm: np.ndarray
    angle_arcmin: np.ndarray

    def to_dict(self) -> list:
        """The curve as a list of ``{"torque_Nm": [N·m], "angle_arcmin": [arcmin]}`` points, in order."""
        return [{"torque_Nm": float(t), "angle_arcmin": float(a)} for t, a in zip(self.torque_Nm, self.angle_arcmin)]


def _curve(torques, dtheta, zero_lo, zero_hi):
    """Curve from torque levels and ring deviations averaged over positions; free play inserted at T=0."""
    angle = -dtheta / RAD_PER_ARCMIN
    order = np.argsort(torques, kind="stable")
    t, a = torques[order], angle[order]
    keep = t != 0.0
    t, a = t[keep], a[keep]
    k = int(np.searchsorted(t, 0.0))
    # zero torque: the free play [lo, hi] of the ring deviation is the wind-up interval [-hi, -lo]
    zt = np.array([0.0, 0.0])
    za = np.array([-zero_hi, -zero_lo]) / RAD_PER_ARCMIN
    return TorqueAngleCurve(np.concatenate([t[:k], zt, t[k:]]), np.concatenate([a[:k], za, a[k:]]))


@dataclass
class Datasheet:
    """Datasheet figures of a loaded drive (see the module docstring for the definitions).

    Scalars (units in the names); per-position arrays over ``wg_angle`` [rad]; the curve.
    """

    model: str
    contact_law: str
    rated_torque_Nm: float
    rated_torque_source: str
    torque_capacity_Nm: float
    load_torque_Nm: float
    allowable_pressure_MPa: float
    lost_motion_arcmin: float
    lost_motion_mean_arcmin: float
    rigidity_Nm_per_arcmin: float
    rigidity_min_Nm_per_arcmin: float
    backlash_arcmin: float
    preload_N: float
    loaded_te_mean_arcsec: float
    loaded_te_ripple_arcsec: float
    loaded_te_windup_arcsec: float
    max_pressure_wg_MPa: float
    max_pressure_ring_MPa: float
    max_pressure_wg_rated_MPa: float
    max_pressure_ring_rated_MPa: float
    preload_pressure_MPa: float
    curve_torque_Nm: np.ndarray
    curve_angle_arcmin: np.ndarray
    wg_angle: np.ndarray
    position_lost_motion_arcmin: np.ndarray
    position_backlash_arcmin: np.ndarray
    position_rigidity_Nm_per_arcmin: np.ndarray
    position_preload_N: np.ndarray
    torques_Nm: np.ndarray
    position_deviation_arcmin: np.ndarray  # (n_positions, n_torques): dtheta, TE sign
    te_wg_angle: np.ndarray
    loaded_te_arcsec: np.ndarray  # dtheta(phi, load torque) over the revolution
    teeth_loaded: np.ndarray  # (n_te,) teeth carrying at the load torque
    torque_share: np.ndarray  # (n_te, n_teeth) share of the torque per tooth (sum 1)
    force_ring_N: np.ndarray  # (n_te, n_teeth) at the load torque
    force_wg_N: np.ndarray
    pressure_ring_MPa: np.ndarray
    pressure_wg_MPa: np.ndarray
    warnings: list = field(default_factory=list)

    @property
    def curve(self) -> TorqueAngleCurve:
        """The torque--angle curve (torque [N·m], ring wind-up [arcmin]) as a :class:`TorqueAngleCurve`."""
        return TorqueAngleCurve(self.curve_torque_Nm, self.curve_angle_arcmin)

    def to_dict(self, arrays: bool = True) -> dict:
        """Plain numbers; ``arrays`` adds the per-position arrays, the curve and the load sharing."""
        scalars = ("model", "contact_law", "rated_torque_Nm", "rated_torque_source", "torque_capacity_Nm",
                   "load_torque_Nm", "allowable_pressure_MPa", "lost_motion_arcmin", "lost_motion_mean_arcmin",
                   "rigidity_Nm_per_arcmin", "rigidity_min_Nm_per_arcmin", "backlash_arcmin", "preload_N",
                   "loaded_te_mean_arcsec", "loaded_te_ripple_arcsec", "loaded_te_windup_arcsec",
                   "max_pressure_wg_MPa", "max_pressure_ring_MPa", "max_pressure_wg_rated_MPa",
                   "max_pressure_ring_rated_MPa", "preload_pressure_MPa")
        out = {k: (getattr(self, k) if isinstance(getattr(self, k), str) else float(getattr(self, k)))
               for k in scalars}
        out["teeth_loaded_min"] = int(self.teeth_loaded.min())
        out["teeth_loaded_max"] = int(self.teeth_loaded.max())
        out["max_tooth_share"] = float(self.torque_share.max())
        out["warnings"] = list(self.warnings)
        if arrays:
            out["curve"] = self.curve.to_dict()
            out["points"] = [
                {"wg_angle_deg": float(np.degrees(p)), "lost_motion_arcmin": float(lm), "backlash_arcmin": float(bl),
                 "rigidity_Nm_per_arcmin": float(k), "preload_N": float(pl)}
                for p, lm, bl, k, pl in zip(self.wg_angle, self.position_lost_motion_arcmin,
                                            self.position_backlash_arcmin, self.position_rigidity_Nm_per_arcmin,
                                            self.position_preload_N)
            ]
            out["load_sharing"] = {
                "wg_angle_deg": np.degrees(self.te_wg_angle).tolist(),
                "teeth_loaded": self.teeth_loaded.astype(int).tolist(),
                "torque_share": self.torque_share.tolist(),
            }
            out["loaded_te_arcsec"] = self.loaded_te_arcsec.tolist()
        return out


def torque_angle_curve(design, load: LoadSpec, errors=None, model: str = "exact", wg_angle=None,
                       n_torque: int = 81, rated_torque=None) -> TorqueAngleCurve:
    """Torque--angle curve from ``-T_R`` to ``+T_R``, wind-up averaged over ``wg_angle`` [rad].

    ``rated_torque`` [N·m] defaults to ``load.rated_torque``, else the torque capacity.
    """
    phi = datasheet_positions(design) if wg_angle is None else np.atleast_1d(np.asarray(wg_angle, dtype=float))
    ts = tooth_set(design, load, phi, errors, model)
    t_r = rated_torque if rated_torque is not None else (load.rated_torque or _capacity_from_set(ts, load))
    torques = np.linspace(-t_r, t_r, n_torque)
    sol = solve_tooth_set(ts, load, torques)
    lo, hi = zero_torque_interval(ts)
    backlash = np.maximum(hi - lo, 0.0)
    mid = np.where(backlash > 0, 0.5 * (lo + hi), 0.0)
    zero_lo = np.where(backlash > 0, lo, mid).mean()
    zero_hi = np.where(backlash > 0, hi, mid).mean()
    if not (backlash > 0).any():
        zero_lo = zero_hi = solve_tooth_set(ts, load, [0.0]).dtheta.mean()
    return _curve(torques, sol.dtheta.mean(axis=0), zero_lo, zero_hi)


def datasheet(design, load: LoadSpec, errors=None, model: str = "exact", wg_angle=None, n_torque: int = 81,
              te_wg_angle=None) -> Datasheet:
    """All datasheet figures of the loaded drive.

    Parameters
    ----------
    design : Design
    load : LoadSpec
    errors : ErrorSet, optional
    model : {"exact", "linear", "paper"}
        Model of each tooth's kinematic TE.
    wg_angle : array_like, optional
        WG positions [rad] of the torque sweep (lost motion, rigidity, backlash, preload, curve,
        capacity); default :func:`datasheet_positions` (36).
    n_torque : int
        Torque levels of the curve from ``-T_R`` to ``+T_R`` (the ±3 %, 50 % and 100 % points are
        solved exactly in addition).
    te_wg_angle : array_like, optional
        WG angles [rad] of the loaded TE and the load sharing at ``load.torque``; default one ring
        revolution at 1 deg steps.
    """
    from swingdrive.te.api import ring_revolution

    require_integer(n_torque, "n_torque", minimum=3)
    phi = datasheet_positions(design) if wg_angle is None else np.atleast_1d(np.asarray(wg_angle, dtype=float))
    ts = tooth_set(design, load, phi, errors, model)
    capacity = _capacity_from_set(ts, load)
    warnings = []
    if load.rated_torque is not None:
        t_r, source = float(load.rated_torque), "rated_torque"
    else:
        t_r, source = capacity, "torque_capacity"
    if not np.isfinite(t_r) or t_r <= 0:
        raise ConfigError(
            f"[load].rated_torque: the drive has no torque capacity (capacity {capacity:g} N·m: the preload "
            f"alone exceeds allowable_pressure={load.allowable_pressure:g} MPa); give a rated_torque")
    f_lm, (f_half, f_full) = LOST_MOTION_FRACTION, RIGIDITY_FRACTIONS
    extra = t_r * np.array([-f_full, -f_half, -f_lm, 0.0, f_lm, f_half, f_full])
    sweep = np.linspace(-t_r, t_r, n_torque)
    sol = solve_tooth_set(ts, load, np.concatenate([sweep, extra]))
    n = len(sweep)
    dt = sol.dtheta
    d = {k: dt[:, n + i] for i, k in enumerate(("-1", "-h", "-l", "0", "+l", "+h", "+1"))}
    lost = (d["-l"] - d["+l"]) / RAD_PER_ARCMIN
    with np.errstate(divide="ignore"):
        k_fwd = (f_full - f_half) * t_r / ((d["+h"] - d["+1"]) / RAD_PER_ARCMIN)
        k_rev = (f_full - f_half) * t_r / ((d["-1"] - d["-h"]) / RAD_PER_ARCMIN)
    rigidity = 0.5 * (k_fwd + k_rev)
    lo, hi = zero_torque_interval(ts)
    backlash = np.maximum(hi - lo, 0.0) / RAD_PER_ARCMIN
    preload = np.where(backlash > 0, 0.0, sol.force_ring[:, n + 3].max(-1))
    preload_p = float(np.where(backlash > 0, 0.0, np.maximum(sol.pressure_ring[:, n + 3].max(-1),
                                                             sol.pressure_wg[:, n + 3].max(-1))).max())
    zero_lo = np.where(backlash > 0, lo, d["0"]).mean()
    zero_hi = np.where(backlash > 0, hi, d["0"]).mean()
    curve = _curve(sweep, dt[:, :n].mean(axis=0), zero_lo, zero_hi)
    # loaded TE and load sharing over a ring revolution at the working torque
    te_phi = ring_revolution(design, DEFAULT_TE_STEP_DEG) if te_wg_angle is None else np.atleast_1d(
        np.asarray(te_wg_angle, dtype=float))
    te_sol = solve_tooth_set(tooth_set(design, load, te_phi, errors, model), load, [load.torque])
    te = te_sol.dtheta[:, 0]
    tq = te_sol.force_ring[:, 0] * te_sol.arm
    total = tq.sum(-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(total != 0, tq / np.where(total != 0, total, 1.0), 0.0)
    if load.torque > capacity:
        warnings.append(f"[load].torque={load.torque:g} N·m exceeds the torque capacity {capacity:.4g} N·m "
                        f"(maximum Hertz pressure above allowable_pressure={load.allowable_pressure:g} MPa)")
    if t_r > capacity * (1 + 1e-9):
        warnings.append(f"[load].rated_torque={t_r:g} N·m exceeds the torque capacity {capacity:.4g} N·m")
    if preload_p > load.allowable_pressure:
        warnings.append(f"preload: the contact pressure at zero torque, {preload_p:.0f} MPa, exceeds "
                        f"allowable_pressure={load.allowable_pressure:g} MPa")
    return Datasheet(
        model=model, contact_law=load.contact_law, rated_torque_Nm=t_r, rated_torque_source=source,
        torque_capacity_Nm=capacity, load_torque_Nm=float(load.torque),
        allowable_pressure_MPa=float(load.allowable_pressure),
        lost_motion_arcmin=float(lost.max()), lost_motion_mean_arcmin=float(lost.mean()),
        rigidity_Nm_per_arcmin=float(rigidity.mean()), rigidity_min_Nm_per_arcmin=float(rigidity.min()),
        backlash_arcmin=float(backlash.max()), preload_N=float(preload.max()),
        loaded_te_mean_arcsec=float(te.mean() / RAD_PER_ARCSEC),
        loaded_te_ripple_arcsec=float(np.ptp(te) / RAD_PER_ARCSEC),
        loaded_te_windup_arcsec=float(-te.mean() / RAD_PER_ARCSEC),
        max_pressure_wg_MPa=float(te_sol.pressure_wg.max()), max_pressure_ring_MPa=float(te_sol.pressure_ring.max()),
        max_pressure_wg_rated_MPa=float(sol.pressure_wg[:, n + 6].max()),
        max_pressure_ring_rated_MPa=float(sol.pressure_ring[:, n + 6].max()),
        preload_pressure_MPa=preload_p,
        curve_torque_Nm=curve.torque_Nm, curve_angle_arcmin=curve.angle_arcmin,
        wg_angle=phi, position_lost_motion_arcmin=lost, position_backlash_arcmin=backlash,
        position_rigidity_Nm_per_arcmin=rigidity, position_preload_N=preload,
        torques_Nm=sweep, position_deviation_arcmin=dt[:, :n] / RAD_PER_ARCMIN,
        te_wg_angle=te_phi, loaded_te_arcsec=te / RAD_PER_ARCSEC, teeth_loaded=te_sol.loaded[:, 0].sum(-1),
        torque_share=share, force_ring_N=te_sol.force_ring[:, 0], force_wg_N=te_sol.force_wg[:, 0],
        pressure_ring_MPa=te_sol.pressure_ring[:, 0], pressure_wg_MPa=te_sol.pressure_wg[:, 0],
        warnings=warnings,
    )
