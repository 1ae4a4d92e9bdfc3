"""Tolerance allocation: the cheapest tolerances that meet a TE budget at a required yield.

This is the paper's stated purpose, "the rational allocation of machining errors and assembling
errors" (Wei 2020, abstract), as an optimisation problem:

    minimise   sum_k c_k / t_k                        (cost: a tighter tolerance costs more)
    subject to P(peak-to-peak TE <= spec) >= yield     (over the drives built to t)
               t_k in [t_k0 / F, t_k0 F]               (a credible range about the drawing's values)

with one tolerance ``t_k`` per error group (a group's entries keep their ratios,
:meth:`~swingdrive.analysis.tolerance.ToleranceSpec.with_group_tolerances`). The reciprocal cost
model is the classic one of tolerance-cost studies (cost grows without bound as the tolerance
closes); the factors ``c_k`` are the ``cost`` of each ``[tolerances]`` entry.

How it is made smooth enough for scipy. The yield of a Monte Carlo sample is a step function of
the tolerances; its equivalent constraint "the yield-quantile of the peak-to-peak is below the
spec" is continuous. With *common random numbers* (every trial tolerance scales the same
standardised draws; :mod:`swingdrive.analysis.tolerance`) each assembly's peak-to-peak is a
continuous, piecewise smooth function of ``t``, so the quantile is too, and SLSQP with finite
differences in ``log t`` (steps of :data:`FD_STEP`, wide enough to step over the kinks between
assemblies) finds the optimum. The peak-to-peak is positively homogeneous of degree one in ``t``
(the models are linear), which gives the starting point (the drawing's tolerances scaled to meet
the spec) and a final exact rescaling onto the constraint.

The optimisation sample decides the ratios between the tolerances. Tuned to its own sample, the
optimum would fall a little short on new drives (the optimiser exploits that sample's luck), so
the overall scale is then calibrated on a second, larger independent sample, and a third, fresh
Monte Carlo verifies the yield of the tolerances found, with its confidence interval: the honest
figure to quote.

Calibrating to the target yield itself would leave the verification below the target half of
the time: the calibration sample's quantile and the verification's yield each carry binomial
noise, of standard deviations ``sqrt(y (1 - y) / n_cal)`` and ``sqrt(y (1 - y) / n_verify)``. The
tolerances are therefore designed for the yield plus a margin,

    y_design = y + z sqrt(y (1 - y) (1 / n_cal + 1 / n_verify)),   z = Phi^-1(VERIFY_CONFIDENCE),

so that the fresh verification meets ``y`` with probability :data:`VERIFY_CONFIDENCE` (the
difference "verified - y" is then normal with mean ``z`` times its standard deviation). The margin
is reported; it shrinks as ``1 / sqrt(n)``, so more verification samples buy looser tolerances.

Lost motion as the metric (``metric="lost_motion"``, issue 9). The budget is then on the loaded
drive's lost motion [arcmin] (MODEL.md sect. 9, per assembly the maximum over the datasheet
positions, solved exactly by :class:`swingdrive.analysis.load_tolerance.LoadedEvaluator`). Lost
motion is *not* homogeneous in the tolerances: the error-free drive already has the elastic lost
motion of its contacts at +-3 % of the rated torque; the gaps add free play on top of it in some
drives and preload (which stiffens the drive and *lowers* the lost motion below the error-free
figure) in others. The high quantiles a yield sets grow with the tolerances (measured: the 90 %
quantile of the paper's drive, rated 100 N·m, goes 0.20, 0.54, 1.96 arcmin for 0.4, 4, 40 um on
rod length, ring profile and WG eccentricity), so every
common rescaling (the start, the landing on the constraint, the calibration) is a bracketed root
search (Brent) on the common log-scale factor instead of one homogeneity step. The cost model, the
optimiser, the common random numbers, the calibration margin and the fresh verification are those
of the TE allocation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, stats

from swingdrive.analysis.defaults import DEFAULT_OPT_SAMPLES, DEFAULT_VERIFY_SAMPLES
from swingdrive.analysis.tolerance import (
    DEFAULT_CONFIDENCE,
    DEFAULT_STEP_DEG,
    MC_COMBINES,
    ToleranceSpec,
    _check_samples,
    _check_seed,
    _choice,
    _wilson,
    draw_assemblies,
    linear_te,
    monte_carlo,
    tolerance_spec_of,
)
from swingdrive.constants import FIRST_ORDER_MODELS
from swingdrive.exceptions import ConfigError
from swingdrive.validation import is_real, require_number

DEFAULT_BOUNDS_FACTOR = 10.0  # a tolerance may move a decade either way from the drawing's value
AT_BOUND_RTOL = 0.05  # a group within 5 % of its loosest bound counts as released by the optimiser
FD_STEP = 1e-3  # finite-difference step in log t: 0.1 % changes, larger than the kinks of the quantile
MAX_ITER = 100  # SLSQP iterations: on the paper drive it converges in ~30; the rest is headroom
FTOL = 1e-3  # relative cost change at which SLSQP stops: 0.1 %, below the ~1.5 % by which the noise of
# a 4000-assembly quantile moves the optimum (a tighter ftol only chases that noise: measured, 1e-4
# never converges within 200 iterations on the paper drive, the cost wandering by 0.5 %)
ALLOC_METRICS = ("peak_to_peak", "lost_motion")
VERIFY_CONFIDENCE = 0.975  # probability that the fresh verification meets the target yield


@dataclass
class AllocationResult:
    """Tolerances that minimise cost at the required yield.

    Attributes
    ----------
    tolerances : dict group -> tolerance [mm]
    spec : ToleranceSpec, the allocated tolerances (every entry, ready for :func:`monte_carlo`)
    cost : float, ``sum c_k / t_k``; ``initial_cost`` the same for the starting tolerances
    predicted_yield : float, on the optimisation sample
    verified_yield, verified_ci : yield of a fresh Monte Carlo and its Wilson interval
    design_yield, margin : the yield the tolerances are calibrated for, ``yield_target + margin``
    success : the budget is met within the bounds (False: the tightest tolerances are returned)
    converged : SLSQP met its convergence test; ``message`` says how it stopped
    """

    spec_rad: float
    yield_target: float
    tolerances: dict
    costs: dict
    cost: float
    initial_tolerances: dict
    initial_cost: float
    predicted_yield: float
    verified_yield: float
    verified_ci: list
    verify_samples: int
    spec: ToleranceSpec
    success: bool
    message: str
    evaluations: int
    design_yield: float = float("nan")
    margin: float = 0.0
    converged: bool = False
    info: dict = field(default_factory=dict)
    bounds_factor: float = DEFAULT_BOUNDS_FACTOR
    metric: str = "peak_to_peak"
    spec_lost_motion_arcmin: float | None = None

    @property
    def at_upper_bound(self) -> list:
        """Groups allocated at their loosest allowed tolerance (``bounds_factor`` x start): the metric
        barely depends on them under this model, so the optimiser lets them go (for example the
        eccentricities, which cancel to first order in the loaded drive). "At" means within
        :data:`AT_BOUND_RTOL`: the final common rescaling to the yield moves every tolerance a little."""
        return [g for g, t in self.tolerances.items()
                if t >= (1.0 - AT_BOUND_RTOL) * self.initial_tolerances[g] * self.bounds_factor]

    def to_dict(self) -> dict:
        return {
            "metric": self.metric,
            "spec_arcsec": math.degrees(self.spec_rad) * 3600.0 if self.metric == "peak_to_peak" else None,
            "spec_lost_motion_arcmin": self.spec_lost_motion_arcmin,
            "yield_target": self.yield_target,
            "tolerances_mm": dict(self.tolerances),
            "cost_factors": dict(self.costs),
            "cost": self.cost,
            "initial_tolerances_mm": dict(self.initial_tolerances),
            "initial_cost": self.initial_cost,
            "predicted_yield": self.predicted_yield,
            "verified_yield": self.verified_yield,
            "verified_yield_ci": list(self.verified_ci),
            "verify_samples": self.verify_samples,
            "design_yield": self.design_yield,
            "margin": self.margin,
            "success": self.success,
            "converged": self.converged,
            "message": self.message,
            "evaluations": self.evaluations,
            "optimizer": dict(self.info.get("slsqp", {})),
            "at_upper_bound": self.at_upper_bound,
        }


def allocate(design, tolerances: ToleranceSpec | dict | None = None, *, spec_rad: float | None = None,
             yield_target: float, samples: int = DEFAULT_OPT_SAMPLES, verify_samples: int = DEFAULT_VERIFY_SAMPLES,
             seed: int = 0, model: str = "linear", combine: str = "loaded", step_deg: float = DEFAULT_STEP_DEG,
             bounds_factor: float = DEFAULT_BOUNDS_FACTOR, costs: dict | None = None, metric: str = "peak_to_peak",
             spec_lost_motion_arcmin: float | None = None, load=None, positions: int | None = None) -> AllocationResult:
    """Cheapest tolerance per error group meeting ``P(metric <= budget) >= yield_target``.

    Parameters
    ----------
    design : Design
    tolerances : ToleranceSpec or dict, optional
        Starting tolerances, distributions and cost factors (default: the paper's 0.006 mm).
    spec_rad : float
        Peak-to-peak TE budget [rad], positive (``metric="peak_to_peak"``).
    yield_target : float
        Required fraction of drives within the budget, in (0, 1).
    samples : int
        Assemblies of the optimisation sample (fixed random streams, seed ``seed``).
    verify_samples : int
        Assemblies of the calibration (seed ``seed + 1``) and of the verification run (seed
        ``seed + 2``), each independent of the optimisation sample. They set the calibration
        margin (module docstring); it must leave the design yield below ``1 - 1 / verify_samples``.
    model : {"linear", "paper"}
    combine : {"loaded", "rigid"}
    step_deg : float
        WG step [deg] of the grid of one ring revolution.
    bounds_factor : float
        Each tolerance stays within ``[t0 / F, t0 F]`` of its starting value ``t0``; ``F > 1``.
    costs : dict, optional
        Cost factors ``c_k`` by group, overriding the ``cost`` entries of the table.
    metric : {"peak_to_peak", "lost_motion"}
        What the budget limits: the peak-to-peak TE of the ``combine`` drive, or the loaded drive's
        lost motion (module docstring; ``combine`` and ``step_deg`` are then not used).
    spec_lost_motion_arcmin : float
        Lost-motion budget [arcmin], positive, above the error-free drive's (``metric="lost_motion"``).
    load : LoadSpec, optional
        Contact law, materials, rated torque of the lost motion (default :class:`~swingdrive.load.LoadSpec`).
    positions : int, optional
        WG positions of the lost motion (:func:`swingdrive.load.datasheet_positions`, default 72).

    Returns
    -------
    AllocationResult
        ``success`` is False when the budget cannot be met within the bounds (the tightest
        tolerances are then returned with their yield).
    """
    _choice("metric", metric, ALLOC_METRICS)
    if metric == "lost_motion":
        if spec_rad is not None:
            raise ConfigError("spec_rad: a TE budget is not used with metric='lost_motion'; give spec_lost_motion_arcmin")
        if spec_lost_motion_arcmin is None:
            raise ConfigError("spec_lost_motion_arcmin: required with metric='lost_motion' (a budget [arcmin])")
        budget = require_number(spec_lost_motion_arcmin, "spec_lost_motion_arcmin", unit="arcmin", allow_negative=False)
        if budget <= 0:
            raise ConfigError(f"spec_lost_motion_arcmin={budget:g}: the lost-motion budget must be positive [arcmin]")
        spec_rad = float("nan")
    else:
        if spec_lost_motion_arcmin is not None:
            raise ConfigError("spec_lost_motion_arcmin: a lost-motion budget needs metric='lost_motion'")
        if spec_rad is None:
            raise ConfigError("spec_rad: required (the peak-to-peak TE budget [rad])")
        spec_rad = require_number(spec_rad, "spec", unit="rad", allow_negative=False)
        if spec_rad <= 0:
            raise ConfigError(f"spec={spec_rad:g} rad: the peak-to-peak TE budget must be positive")
        budget = spec_rad
    if not is_real(yield_target) or not 0.0 < yield_target < 1.0:
        raise ConfigError(f"yield={yield_target!r}: must lie strictly between 0 and 1")
    samples = _check_samples(samples)
    verify_samples = _check_samples(verify_samples, "verify_samples")
    seed = _check_seed(seed)
    _choice("model", model, FIRST_ORDER_MODELS)
    _choice("combine", combine, MC_COMBINES)
    bounds_factor = require_number(bounds_factor, "bounds_factor")
    if bounds_factor <= 1.0:
        raise ConfigError(f"bounds_factor={bounds_factor:g}: must be greater than 1")
    spec = tolerance_spec_of(tolerances, design)
    groups = list(spec.groups)
    if not groups:
        raise ConfigError("tolerances: every tolerance is 0, there is nothing to allocate")
    cost_f = {g: float(spec.costs.get(g, 1.0)) for g in groups}
    for g, c in (costs or {}).items():
        if g not in cost_f:
            raise ConfigError(f"costs: {g!r} is not a toleranced group ({', '.join(groups)})")
        c = require_number(c, f"costs[{g}]", allow_negative=False)
        if c <= 0:
            raise ConfigError(f"costs[{g}]={c:g}: must be positive (the cost model is c / t)")
        cost_f[g] = c
    c_vec = np.array([cost_f[g] for g in groups])
    t0 = np.array([spec.group_tolerance(g) for g in groups])
    margin = calibration_margin(yield_target, verify_samples, verify_samples)
    level = yield_target + margin  # the quantile level the tolerances are designed for
    if level > 1.0 - 1.0 / verify_samples:
        # smallest n with y + a / sqrt(n) + 1 / n <= 1, a = z sqrt(2 y (1 - y)): a quadratic in 1 / sqrt(n)
        a = _z() * math.sqrt(2 * yield_target * (1 - yield_target))
        need = math.ceil(1.0 / ((-a + math.sqrt(a * a + 4 * (1 - yield_target))) / 2) ** 2)
        raise ConfigError(f"verify_samples={verify_samples}: too few to verify yield={yield_target:g} with "
                          f"{100 * VERIFY_CONFIDENCE:g} % confidence (the calibration margin {margin:.3g} leaves no room "
                          f"below 1); use at least about {need}")

    # fixed draws (common random numbers) and the unscaled evaluator in the draw layout
    cols = spec.draw_columns
    unit_scale = spec.scale()[cols]  # entry tolerances at the starting point
    group_of_col = np.array([_group_of(spec, c) for c in cols])
    ref = {g: spec.group_tolerance(g) for g in groups}
    evaluations = [0]
    if metric == "lost_motion":
        from swingdrive.analysis.load_tolerance import CHUNK_ROWS, DEFAULT_POSITIONS, LoadedEvaluator
        from swingdrive.load import LoadSpec

        load = LoadSpec() if load is None else load
        positions = DEFAULT_POSITIONS if positions is None else positions
        ev = LoadedEvaluator(design, spec, load=load, model=model, positions=positions)
        n_par = spec.scale().size
        chunk = max(1, CHUNK_ROWS // positions)

        def _draws(seed_):
            z_ = np.zeros((samples_of[seed_], n_par))
            z_[:, cols] = draw_assemblies(spec, seed_, 0, samples_of[seed_], layout="draws")
            return z_

        samples_of = {seed: samples, seed + 1: verify_samples}
        z = _draws(seed)

        def metric_values(s, draws):
            sf = np.zeros(n_par)
            sf[cols] = s
            return np.concatenate([ev.figures(draws[a:a + chunk] * sf, lost_motion_only=True)["lm"]
                                   for a in range(0, draws.shape[0], chunk)])
    else:
        base = linear_te(design, None, model=model, combine=combine, orders=(), wg_orders=spec.wg_orders,
                         step_deg=step_deg)
        z = draw_assemblies(spec, seed, 0, samples, layout="draws")

        def metric_values(s, draws):
            return base.scaled(s, rows=cols).metrics(draws)["peak_to_peak"]

    def quantile_p2p(t, values=False, draws=None):
        factors = {g: t[k] / ref[g] for k, g in enumerate(groups)}
        s = unit_scale * np.array([factors.get(g, 1.0) for g in group_of_col])
        evaluations[0] += 1
        v = metric_values(s, z if draws is None else draws)
        return v if values else float(np.quantile(v, level))

    lo, hi = np.log(t0 / bounds_factor), np.log(t0 * bounds_factor)
    homogeneous = metric == "peak_to_peak"
    if homogeneous:
        q0 = quantile_p2p(t0)
        # homogeneity: scaling every tolerance by s scales every peak-to-peak by s
        y_start = np.clip(np.log(t0 * spec_rad / q0), lo, hi)
    else:
        y_start = _rescale_root(np.log(t0), quantile_p2p, budget, lo, hi)
    log_spec = math.log(budget)

    def cost(y):
        return float(np.sum(c_vec * np.exp(-y)))

    def cost_grad(y):
        return -c_vec * np.exp(-y)

    def constraint(y):  # >= 0 when the design yield is met
        return np.array([log_spec - math.log(quantile_p2p(np.exp(y)))])

    scale0 = cost(np.log(t0))  # the objective is normalised so that SLSQP's ftol is relative
    sol = optimize.minimize(lambda y: cost(y) / scale0, y_start, jac=lambda y: cost_grad(y) / scale0,
                            method="SLSQP", bounds=list(zip(lo, hi)), constraints=[{"type": "ineq", "fun": constraint}],
                            options={"maxiter": MAX_ITER, "eps": FD_STEP, "ftol": FTOL})
    y = np.clip(sol.x, lo, hi)
    rescale = _rescale if homogeneous else _rescale_root
    # land on the constraint: rescale (homogeneity, or a root search), clipped to the bounds
    y = rescale(y, quantile_p2p, budget, lo, hi)
    # calibrate the overall scale on an independent, larger sample: the optimum is tuned to its own
    # sample and would fall a little short on new drives (a winner's curse of ~1 % in yield)
    cal_z = draw_assemblies(spec, seed + 1, 0, verify_samples, layout="draws") if homogeneous else _draws(seed + 1)
    y = rescale(y, lambda t, values=False: quantile_p2p(t, values, cal_z), budget, lo, hi)
    t = np.exp(y)
    q = quantile_p2p(t, draws=cal_z)
    feasible = q <= budget * (1 + 1e-9)
    predicted = float(np.mean(quantile_p2p(t, values=True) <= budget))
    tol = {g: float(t[k]) for k, g in enumerate(groups)}
    allocated = spec.with_group_tolerances(tol)
    if homogeneous:
        check = monte_carlo(design, allocated, samples=verify_samples, seed=seed + 2, model=model, combine=combine,
                            step_deg=step_deg, orders=())
        ver = check.yield_at(spec_rad)
    else:
        from swingdrive.analysis.load_tolerance import load_monte_carlo

        check = load_monte_carlo(design, allocated, samples=verify_samples, seed=seed + 2, load=load, model=model,
                                 positions=positions, spec_lost_motion_arcmin=budget)
        ver = _wilson(int(np.count_nonzero(check.lost_motion_arcmin <= budget)), verify_samples, DEFAULT_CONFIDENCE)
    converged = bool(sol.success)
    how = (f"SLSQP converged in {sol.nit} iterations (cost change < {100 * FTOL:g} %)" if converged else
           f"SLSQP did not converge ({sol.message}, status {sol.status}, {sol.nit} iterations): the tolerances "
           f"meet the budget, a cheaper allocation may exist")
    if not feasible:
        got = f"{math.degrees(q) * 3600:.4g} arcsec" if homogeneous else f"{q:.4g} arcmin"
        msg = (f"the budget cannot be met within bounds_factor={bounds_factor:g}: at the tightest tolerances the "
               f"{level:.4g}-quantile of {'peak-to-peak' if homogeneous else 'lost motion'} is {got}")
    else:
        msg = ("optimum found; " if converged else "") + how
    info = {"slsqp": {"converged": converged, "status": int(sol.status), "message": str(sol.message),
                      "iterations": int(sol.nit), "ftol": FTOL, "maxiter": MAX_ITER}}
    return AllocationResult(spec_rad, float(yield_target), tol, cost_f, cost(y), {g: float(v) for g, v in zip(groups, t0)},
                            cost(np.log(t0)), predicted, ver["yield"], ver["ci"], verify_samples, allocated,
                            bool(feasible), msg, evaluations[0], level, margin, converged, info, bounds_factor,
                            metric, budget if metric == "lost_motion" else None)


def _z() -> float:
    return float(stats.norm.ppf(VERIFY_CONFIDENCE))


def calibration_margin(yield_target: float, calibration_samples: int, verify_samples: int) -> float:
    """Yield margin so that a fresh verification of ``verify_samples`` meets ``yield_target`` with
    probability :data:`VERIFY_CONFIDENCE`: ``z sqrt(y (1 - y) (1 / n_cal + 1 / n_verify))``."""
    y = yield_target
    return _z() * math.sqrt(y * (1 - y) * (1.0 / calibration_samples + 1.0 / verify_samples))


def _rescale(y, quantile, spec_rad, lo, hi):
    """Scale every tolerance by one factor so that the quantile meets the spec (within the bounds).

    The peak-to-peak is homogeneous of degree one in the tolerances, so one step is exact unless
    a bound clips; a few steps settle the clipped case.
    """
    for _ in range(4):
        q = quantile(np.exp(y))
        step = math.log(spec_rad / q)
        y = np.clip(y + step, lo, hi)
        if abs(step) < 1e-12:
            break
    return y


def _rescale_root(y, quantile, budget, lo, hi):
    """One common log-factor ``c`` on every tolerance (clipped to the bounds) with ``quantile = budget``.

    For a metric that is not homogeneous in the tolerances (lost motion: an elastic part that no
    tolerance removes, plus the free play of the gaps): Brent's method on ``log q - log budget``,
    which grows with ``c``. Returns the tightest (loosest) allocation when even that misses (meets)
    the budget.
    """
    def f(c):
        return math.log(quantile(np.exp(np.clip(y + c, lo, hi)))) - math.log(budget)

    c_lo, c_hi = float(np.min(lo - y)), float(np.max(hi - y))
    if f(c_lo) >= 0.0:
        return np.clip(y + c_lo, lo, hi)
    if f(c_hi) <= 0.0:
        return np.clip(y + c_hi, lo, hi)
    c = optimize.brentq(f, c_lo, c_hi, xtol=1e-6, rtol=1e-9)  # 1e-6 in log t: 1 ppm of each tolerance
    y_new = np.clip(y + c, lo, hi)
    if f(c) > 0.0:  # land on the feasible side of the root
        y_new = np.clip(y + c - 1e-6, lo, hi)
    return y_new


def _group_of(spec: ToleranceSpec, column: int) -> str:
    for it in spec.items:
        if column in it.columns:
            return it.group
    raise ValueError(f"parameter column {column} belongs to no tolerance entry")
