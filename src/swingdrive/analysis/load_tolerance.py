"""Tolerances of the loaded drive: lost motion, backlash, preload and loaded TE of built drives (issue 9).

Each assembly drawn by :func:`swingdrive.analysis.tolerance_spec.draw_assemblies` (the same assemblies
as ``swingdrive tolerance`` for the same seed) is a set of per-tooth gaps ``g_j = OT_s e_j``: a
matrix product of its parameter vector with the gap influence tensor of a first-order model
(``linear`` or ``paper``; the linear gap where the model masks a dwell tooth). Its datasheet
figures follow from the elastic equilibrium (MODEL.md sect. 9):

- **lost motion, backlash, preload** are nonlinear in the gaps by nature (a contact opens, the
  free play is a max/min over teeth), so they are always solved exactly, every assembly and
  position at once (the solver of :mod:`swingdrive.load.solver` is vectorised over rows, and the
  rows here are assembly x position);
- **loaded TE** at ``[load] torque`` is first linearised about the error-free equilibrium: the
  stiffness-weighted mean ``sum_j w_j e_j`` of the loaded teeth (one influence matrix, a matrix
  product per chunk). Where the linearised state loads a different set of teeth than the
  error-free drive (a tooth unloads, or a return tooth engages), the linearisation is not the
  drive: those assemblies are detected and re-solved exactly, and the run reports how many (a tooth
  at a dwell, whose change carries less than 0.1 % of the torque, does not count).

Positions: :func:`swingdrive.load.datasheet_positions` (default 72), which visit the whole ring
revolution and every mesh phase; the loaded TE peak-to-peak is taken over the same positions.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from swingdrive.analysis.tolerance_spec import BLOCK, draw_assemblies
from swingdrive.exceptions import ConfigError
from swingdrive.load import LoadSpec, datasheet_positions, torque_capacity
from swingdrive.load.solver import (
    RAD_PER_ARCMIN,
    RAD_PER_ARCSEC,
    ToothSet,
    contact_forces,
    solve_tooth_set,
    tangent_weights,
    tooth_set_from_te,
    zero_torque_interval,
)
from swingdrive.validation import require_integer

DEFAULT_POSITIONS = 72
RESOLVE_REL = 1e-3  # a tooth changing between loaded and unloaded triggers the exact solve when the force of
# its approach, times its arm, exceeds 0.1 % of the load torque: below that the linearisation's error is smaller
CHUNK_ROWS = 40_000  # assembly-positions solved together: ~40k x 10 teeth x 4 torques work arrays (~10 MB)


@dataclass
class LoadToleranceResult:
    """Per-assembly datasheet figures of a Monte Carlo of the loaded drive.

    Arrays have one value per assembly: ``lost_motion_arcmin`` (max over positions),
    ``backlash_arcmin`` (max), ``preload_N`` (max contact force at zero torque),
    ``loaded_te_p2p_arcsec`` and ``loaded_te_mean_arcsec`` (error part at the load torque,
    wind-up of the error-free drive left out), ``resolved`` (True where the loaded set changed and
    the loaded TE was solved exactly).
    """

    samples: int
    seed: int
    model: str
    load_torque_Nm: float
    rated_torque_Nm: float
    positions: int
    lost_motion_arcmin: np.ndarray
    backlash_arcmin: np.ndarray
    preload_N: np.ndarray
    loaded_te_p2p_arcsec: np.ndarray
    loaded_te_mean_arcsec: np.ndarray
    resolved: np.ndarray
    spec_lost_motion_arcmin: float | None = None
    info: dict = field(default_factory=dict)

    @property
    def exact_resolves(self) -> int:
        """Assemblies whose loaded set of teeth differs from the error-free drive's (solved exactly)."""
        return int(self.resolved.sum())

    @property
    def lost_motion_yield(self) -> float | None:
        """Share of assemblies whose lost motion is within ``spec_lost_motion_arcmin`` [-].

        Returns
        -------
        float or None
            The fraction in [0, 1] of assemblies with ``lost_motion_arcmin <= spec_lost_motion_arcmin``
            (both [arcmin]); None when no lost-motion spec was given.
        """
        if self.spec_lost_motion_arcmin is None:
            return None
        return float(np.mean(self.lost_motion_arcmin <= self.spec_lost_motion_arcmin))

    def to_dict(self) -> dict:
        """The settings of the run and the statistics of each figure, as plain values (for ``--json``).

        Returns
        -------
        dict
            ``samples``, ``seed``, ``model``, ``load_torque_Nm`` and ``rated_torque_Nm`` [N·m],
            ``positions``; for each of ``lost_motion_arcmin`` and ``backlash_arcmin`` [arcmin],
            ``preload_N`` [N], ``loaded_te_p2p_arcsec`` and ``loaded_te_mean_arcsec`` [arcsec] a dict
            ``{"mean", "std", "p50", "p95", "p99", "max"}`` in that unit; ``exact_resolves``,
            ``spec_lost_motion_arcmin`` [arcmin], ``lost_motion_yield`` [-] and the entries of ``info``.
        """
        def stats(v):
            return {"mean": float(v.mean()), "std": float(v.std()), "p50": float(np.percentile(v, 50)),
                    "p95": float(np.percentile(v, 95)), "p99": float(np.percentile(v, 99)), "max": float(v.max())}

        return {
            "samples": self.samples, "seed": self.seed, "model": self.model, "load_torque_Nm": self.load_torque_Nm,
            "rated_torque_Nm": self.rated_torque_Nm, "positions": self.positions,
            "lost_motion_arcmin": stats(self.lost_motion_arcmin), "backlash_arcmin": stats(self.backlash_arcmin),
            "preload_N": stats(self.preload_N), "loaded_te_p2p_arcsec": stats(self.loaded_te_p2p_arcsec),
            "loaded_te_mean_arcsec": stats(self.loaded_te_mean_arcsec),
            "exact_resolves": self.exact_resolves, "spec_lost_motion_arcmin": self.spec_lost_motion_arcmin,
            "lost_motion_yield": self.lost_motion_yield, **self.info,
        }


def gap_tensor(design, wg_angle, model: str = "linear", wg_orders=()):
    """Gap influence ``G`` [mm/mm] ``(n_phi, n_teeth, n_params)``: ``g = G @ params``, and the ideal state."""
    from swingdrive.te.first_order import first_order_coefficients

    c = first_order_coefficients(design, wg_angle, None, model, mask=model != "linear")
    per = c.matrix(design, tuple(wg_orders))
    arm = design.direction * c.state.OT
    gaps = arm[..., None] * per
    if model != "linear" and not c.valid.all():  # masked (dwell) teeth: the linear gap, finite where the TE is not
        lin = arm[..., None] * first_order_coefficients(design, wg_angle, None, "linear", mask=False).matrix(
            design, tuple(wg_orders))
        gaps = np.where(c.valid[..., None], gaps, lin)
    return gaps, c.state


def _stacked(base: ToothSet, gaps) -> ToothSet:
    """Tooth set of ``n_asm`` assemblies stacked row-wise: rows = assembly x position."""
    n_asm = gaps.shape[0]

    def rep(a):
        return np.broadcast_to(a, (n_asm,) + a.shape).reshape((-1,) + a.shape[1:])

    g = gaps.reshape((-1, gaps.shape[-1]))
    arm = rep(base.arm)
    with np.errstate(invalid="ignore", divide="ignore"):
        e = np.where(arm != 0, g / np.where(arm != 0, arm, 1.0), 0.0)
    return ToothSet(rep(base.wg_angle), base.teeth, arm, rep(base.arm_wg), rep(base.rho), g, rep(base.compliance),
                    base.exponent, rep(base.radius_wg), rep(base.radius_ring), e)


def load_monte_carlo(design, spec, *, samples: int, seed: int = 0, load: LoadSpec | None = None, model: str = "linear",
                     positions: int = DEFAULT_POSITIONS, spec_lost_motion_arcmin: float | None = None,
                     progress=None) -> LoadToleranceResult:
    """Monte Carlo of the loaded drive's datasheet figures over built assemblies.

    Parameters
    ----------
    design : Design
    spec : ToleranceSpec
        Tolerances (:func:`swingdrive.config.tolerances_from_table`).
    samples : int
        Assemblies.
    seed : int
        Seed of the draws (the same assemblies as :func:`swingdrive.analysis.tolerance.monte_carlo`).
    load : LoadSpec, optional
        Contact law, materials, load torque; rated torque ``load.rated_torque`` or the error-free
        drive's torque capacity.
    model : {"linear", "paper"}
        First-order model of the per-tooth gaps.
    positions : int
        WG positions (:func:`swingdrive.load.datasheet_positions`).
    spec_lost_motion_arcmin : float, optional
        Lost-motion budget [arcmin]: the yield is the fraction of assemblies within it.
    progress : callable, optional
        Called with the number of assemblies done.
    """
    if model not in ("linear", "paper"):
        raise ConfigError(f"model={model!r}: the loaded Monte Carlo takes a first-order gap model, linear or paper")
    require_integer(samples, "samples")
    if spec_lost_motion_arcmin is not None and not (np.isfinite(spec_lost_motion_arcmin) and spec_lost_motion_arcmin > 0):
        raise ConfigError(f"spec_lost_motion_arcmin={spec_lost_motion_arcmin!r}: must be a positive number [arcmin]")
    load = LoadSpec() if load is None else load
    ev = LoadedEvaluator(design, spec, load=load, model=model, positions=positions)
    out = {k: np.zeros(samples) for k in ("lm", "bl", "pre", "p2p", "mean")}
    resolved = np.zeros(samples, dtype=bool)
    scale = spec.scale()
    per_chunk = max(BLOCK, (CHUNK_ROWS // positions) // BLOCK * BLOCK)
    for start in range(0, samples, per_chunk):
        stop = min(samples, start + per_chunk)
        f = ev.figures(draw_assemblies(spec, seed, start, stop) * scale)
        for k in out:
            out[k][start:stop] = f[k]
        resolved[start:stop] = f["resolved"]
        if progress:
            progress(stop)
    return LoadToleranceResult(samples, seed, model, ev.t_load, ev.t_r, positions, out["lm"], out["bl"], out["pre"],
                               out["p2p"], out["mean"], resolved, spec_lost_motion_arcmin,
                               {"error_free_lost_motion_arcmin": ev.error_free_lost_motion_arcmin})


class LoadedEvaluator:
    """The loaded drive's datasheet figures of many assemblies, from their parameter vectors [mm].

    Built once per design, tolerances (for the parameter layout), load and positions; :meth:`figures`
    takes a block of assemblies ``(n, n_params)`` [mm] (the Monte Carlo, the Sobol indices).
    """

    def __init__(self, design, spec, *, load: LoadSpec | None = None, model: str = "linear",
                 positions: int = DEFAULT_POSITIONS):
        load = LoadSpec() if load is None else load
        phi = datasheet_positions(design, positions)
        self.gaps, state = gap_tensor(design, phi, model, spec.wg_orders)
        self.base = base = tooth_set_from_te(design, load, state)
        self.load = load
        self.t_r = float(load.rated_torque) if load.rated_torque is not None else torque_capacity(design, load, wg_angle=phi)
        self.t_load = float(load.torque)
        w, _ = tangent_weights(base, load, self.t_load)
        # the error-free mesh deviation at the load torque [rad]: the teeth's approach follows it, and the
        # exact solves give it; a structure in series (structure_stiffness) adds T / K_s to the ring's
        # deviation of every assembly alike, so it is in neither the reference nor the error part
        self.te0 = solve_tooth_set(base, load, [self.t_load], pressures=False).mesh_dtheta[:, 0]
        with np.errstate(invalid="ignore", divide="ignore"):
            per_arm = np.where(base.arm != 0, w / np.where(base.arm != 0, base.arm, 1.0), 0.0)
        self.te_coeffs = np.einsum("pt,ptk->pk", per_arm, self.gaps)  # (n_pos, K) [rad/mm]
        self.loaded0 = solve_tooth_set(base, load, [self.t_load]).loaded[:, 0, :]
        self.torques = np.array([-0.03 * self.t_r, 0.03 * self.t_r, 0.0])
        d0 = solve_tooth_set(base, load, self.torques[:2]).mesh_dtheta
        # a structure in series winds up by T / K_s whatever the errors: over the lost-motion band
        # (-3 % to +3 % T_R) that is 0.06 T_R / K_s [arcmin] added to every assembly (as the datasheet has it)
        ks = load.structure_stiffness
        self.structure_lm_arcmin = 0.0 if ks is None else float(self.torques[1] - self.torques[0]) / ks
        self.error_free_lost_motion_arcmin = float((d0[:, 0] - d0[:, 1]).max() / RAD_PER_ARCMIN) + self.structure_lm_arcmin
        # the warm start of every exact solve: the error-free tangent state at each torque (+-3 % T_R and
        # the load torque), moved by the linearised TE of the assembly's gaps
        warm_t = np.array([self.torques[0], self.torques[1], self.t_load])
        sol0 = solve_tooth_set(base, load, warm_t, pressures=False)
        _, dp0 = contact_forces(base, sol0.mesh_dtheta)
        k0 = base.arm[:, None, :] ** 2 * dp0  # (n_pos, 3, n_t) tangent tooth stiffnesses
        tot = k0.sum(-1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            per = np.where(tot > 0, base.arm[:, None, :] * dp0 / np.where(tot > 0, tot, 1.0), 0.0)
        self.warm_x0 = sol0.mesh_dtheta  # (n_pos, 3) [rad]
        self.warm_coeffs = np.einsum("pit,ptk->pik", per, self.gaps)  # (n_pos, 3, K) [rad/mm]

    def figures(self, z, lost_motion_only: bool = False, warm: bool = True) -> dict:
        """Per-assembly ``lm`` (lost motion [arcmin]), ``bl`` (backlash [arcmin]), ``pre`` (preload [N]),
        ``p2p`` and ``mean`` (loaded TE [arcsec]) and ``resolved`` for parameters ``z`` (n, K) [mm].

        ``warm=True`` starts every exact solve from the linearisation about the error-free tangent
        state and solves the zero-torque equilibrium only where the drive is preloaded (elsewhere the
        preload is 0 by definition); ``warm=False`` is the cold-started path of the first version,
        kept as the reference the warm path must reproduce to round-off (tests/test_load_tolerance.py).
        """
        if warm:
            return self._figures_warm(z, lost_motion_only)
        base, load, t_load = self.base, self.load, self.t_load
        n = z.shape[0]
        n_pos = base.arm.shape[0]
        g = np.einsum("ptk,nk->npt", self.gaps, z)  # (n, n_pos, n_t) [mm]
        ts = _stacked(base, g)
        torques = self.torques[:2] if lost_motion_only else self.torques
        sol = solve_tooth_set(ts, load, torques, pressures=False)
        dt = sol.mesh_dtheta.reshape(n, n_pos, len(torques))
        out = {"lm": ((dt[..., 0] - dt[..., 1]) / RAD_PER_ARCMIN).max(1) + self.structure_lm_arcmin}
        if lost_motion_only:
            return out
        lo, hi = zero_torque_interval(ts)
        out["bl"] = (np.maximum(hi - lo, 0.0) / RAD_PER_ARCMIN).reshape(n, n_pos).max(1)
        free = (hi - lo).reshape(n, n_pos) > 0
        out["pre"] = np.where(free, 0.0, sol.force_ring[:, 2, :].max(-1).reshape(n, n_pos)).max(1)
        # loaded TE: linearised, then exact where the linearised state loads another set of teeth
        te_lin, changed = self._linearised_te(z, g, t_load)
        te = te_lin.copy()
        if changed.any():
            idx = np.flatnonzero(changed)
            exact = solve_tooth_set(_stacked(base, g[idx]), load, [t_load], pressures=False).mesh_dtheta[:, 0]
            te[idx] = exact.reshape(len(idx), n_pos) - self.te0[None, :]
        out["resolved"] = changed
        out["p2p"] = np.ptp(te, axis=1) / RAD_PER_ARCSEC
        out["mean"] = te.mean(axis=1) / RAD_PER_ARCSEC
        return out


    def _linearised_te(self, z, g, t_load):
        """Loaded TE linearised about the error-free state, ``(n, n_pos)`` [rad] (the part the errors add),
        and which assemblies load another set of teeth than that state, so must be solved exactly.

        A tooth that changes side matters only if the force its approach stands for moves a noticeable
        part of the torque (teeth at a dwell flip on nanometres and carry nothing).
        """
        base = self.base
        te_lin = z @ self.te_coeffs.T
        s_lin = g - base.arm[None] * (self.te0[None, :] + te_lin)[..., None]
        flip = (s_lin > 0) != self.loaded0[None]
        force = (np.abs(s_lin) / base.compliance[None]) ** (1.0 / base.exponent)
        changed = (flip & (np.abs(base.arm)[None] * force > RESOLVE_REL * 1000.0 * max(abs(t_load), 1e-9))).any(axis=(1, 2))
        return te_lin, changed

    def _warm_solve(self, g, rows, which, torque):
        """Exact mesh deviations [rad] (len(rows),) of assembly-position ``rows`` at ``torque`` [N·m],
        warm-started from error-free tangent state ``which`` (0: -3 %, 1: +3 % T_R, 2: load torque)."""
        n_pos = self.base.arm.shape[0]
        a, p = np.divmod(rows, n_pos)
        ts = _stacked_rows(self.base, g.reshape(-1, g.shape[-1])[rows], p)
        x0 = self.warm_x0[p, which] + np.einsum("nk,nk->n", self._z[a], self.warm_coeffs[p, which])
        # first bracket: the linearisation is good to a small part of the deviation it predicts; the
        # bracket widens itself (x3 per step) where a tooth engaging or unloading moves the root further
        width = 0.02 * np.abs(x0) + 0.02 * np.abs(self.warm_x0[p, which]) + 1e-7
        return solve_tooth_set(ts, self.load, [torque], pressures=False, x0=x0[:, None],
                               width0=width[:, None]).mesh_dtheta[:, 0], ts

    def _figures_warm(self, z, lost_motion_only):
        base, t_load = self.base, self.t_load
        n = z.shape[0]
        n_pos, n_t = base.arm.shape
        self._z = z
        g = np.einsum("ptk,nk->npt", self.gaps, z)  # (n, n_pos, n_t) [mm]
        every = np.arange(n * n_pos)
        lo_t, ts_all = self._warm_solve(g, every, 0, self.torques[0])
        hi_t, _ = self._warm_solve(g, every, 1, self.torques[1])
        out = {"lm": ((lo_t - hi_t).reshape(n, n_pos) / RAD_PER_ARCMIN).max(1) + self.structure_lm_arcmin}
        if lost_motion_only:
            return out
        lo, hi = zero_torque_interval(ts_all)
        out["bl"] = (np.maximum(hi - lo, 0.0) / RAD_PER_ARCMIN).reshape(n, n_pos).max(1)
        pre = np.zeros(n * n_pos)
        tight = np.flatnonzero(hi - lo <= 0)  # preloaded: the zero-torque state lies in [hi, lo]
        if tight.size:
            a, p = np.divmod(tight, n_pos)
            ts = _stacked_rows(base, g.reshape(-1, n_t)[tight], p)
            mid = 0.5 * (lo[tight] + hi[tight])
            half = 0.5 * (lo[tight] - hi[tight]) + 1e-12
            x = solve_tooth_set(ts, self.load, [0.0], pressures=False, x0=mid[:, None], width0=half[:, None])
            pre[tight] = x.force_ring[:, 0, :].max(-1)
        out["pre"] = pre.reshape(n, n_pos).max(1)
        te_lin, changed = self._linearised_te(z, g, t_load)
        te = te_lin.copy()
        if changed.any():
            idx = np.flatnonzero(changed)
            rows = (idx[:, None] * n_pos + np.arange(n_pos)[None, :]).ravel()
            exact, _ = self._warm_solve(g, rows, 2, t_load)
            te[idx] = exact.reshape(len(idx), n_pos) - self.te0[None, :]
        out["resolved"] = changed
        out["p2p"] = np.ptp(te, axis=1) / RAD_PER_ARCSEC
        out["mean"] = te.mean(axis=1) / RAD_PER_ARCSEC
        self._z = None
        return out


def _stacked_rows(base: ToothSet, g, pos) -> ToothSet:
    """Tooth set of rows with gaps ``g`` (m, n_teeth) [mm] at positions ``pos`` (m,) of ``base``."""
    arm = base.arm[pos]
    with np.errstate(invalid="ignore", divide="ignore"):
        e = np.where(arm != 0, g / np.where(arm != 0, arm, 1.0), 0.0)
    return ToothSet(base.wg_angle[pos], base.teeth, arm, base.arm_wg[pos], base.rho[pos], g, base.compliance[pos],
                    base.exponent, base.radius_wg[pos], base.radius_ring[pos], e)
