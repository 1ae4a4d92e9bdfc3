"""Which error matters: the paper's one-at-a-time ranking and Sobol indices over the error groups.

Two questions, two answers.

- *One at a time* (Wei 2020, sect. 5, Fig. 6): each of the six error types alone at a fixed
  size (the paper's 0.006 mm and pi/3, or the ``[errors]`` table), and the TE it causes.
  Deterministic and easy to read, but it says nothing about errors acting together, and its
  ranking depends on the phases chosen.
- *Sobol indices*: with every error random within its tolerance, the share of the variance of the
  TE peak-to-peak that each group explains alone (first order ``S1``) and including its
  interactions with the others (total order ``ST``). A group with a small ``ST`` can be
  toleranced loosely whatever the others do; ``ST - S1`` measures how much a group acts through
  interactions (the peak-to-peak is a max minus a min, not a sum, so interactions exist even
  though the TE itself is linear in the errors).

The Sobol inputs are the six groups, but underneath each group is many independent random
variables (one per rod, per tooth space, an eccentricity's radius and direction). They are all
written as U(0, 1) variables mapped by inverse CDFs to their laws
(:meth:`~swingdrive.analysis.tolerance.ToleranceSpec.from_uniform`) and SALib's ``groups``
option computes the indices of each group of variables: exact group indices, by Saltelli's
estimators on a scrambled Sobol' sequence, with bootstrap confidence intervals. The TE is
evaluated by the fast matrix path, so ``samples * (groups + 2)`` evaluations cost little.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from swingdrive.analysis.defaults import DEFAULT_SOBOL_SAMPLES
from swingdrive.analysis.tolerance import (
    DEFAULT_STEP_DEG,
    METRICS,
    ToleranceSpec,
    _check_confidence,
    _check_seed,
    _choice,
    linear_te,
    tolerance_spec_of,
)
from swingdrive.exceptions import ConfigError
from swingdrive.te.api import transmission_error
from swingdrive.te.errors import ERROR_GROUPS, ERROR_KEYS, ErrorSet, paper_errors
from swingdrive.validation import is_integer

DEFAULT_RESAMPLES = 200  # bootstrap resamples of SALib's confidence intervals
EVAL_ROWS = 16384  # model evaluations per chunk: bounded memory for any sample size


@dataclass
class OATResult:
    """One-at-a-time TE of each error group [rad], ranked by max |TE| (largest first)."""

    model: str
    combine: str
    groups: list
    max_abs: np.ndarray
    peak_to_peak: np.ndarray
    curves: dict = field(default_factory=dict)  # group -> TEResult (for plotting)

    def plot(self, fig=None):
        """Bar chart of the max |TE| [deg] per error group; returns the Figure (:func:`~swingdrive.plot.tolerance_plots.plot_oat`)."""
        from swingdrive.plot.tolerance_plots import plot_oat

        return plot_oat(self, fig=fig)

    def to_dict(self) -> dict:
        return {
            "method": "oat",
            "model": self.model,
            "combine": self.combine,
            "ranking": [
                {"group": g, "max_abs_deg": math.degrees(m), "peak_to_peak_deg": math.degrees(p)}
                for g, m, p in zip(self.groups, self.max_abs, self.peak_to_peak)
            ],
        }


def one_at_a_time(design, errors: ErrorSet | None = None, *, model: str = "paper", combine: str = "single",
                  tooth: int = 0, step_deg: float = DEFAULT_STEP_DEG) -> OATResult:
    """The paper's ranking: TE of each error group alone over one ring revolution.

    Parameters
    ----------
    design : Design
    errors : ErrorSet, optional
        The errors to split into groups (default: the paper's conditions, Wei 2020 sect. 5:
        0.006 mm and pi/3 for every error, :func:`~swingdrive.te.errors.paper_errors`).
    model : {"paper", "linear", "exact"}
        Default ``paper`` with ``single``: the paper's own curves (Fig. 6).
    combine : {"single", "rigid", "loaded"}
    tooth : int
        Tooth followed with ``single``.
    step_deg : float
        WG step [deg].

    Returns
    -------
    OATResult
        Groups ranked by max |TE| [rad]; groups with no error are left out.
    """
    errors = paper_errors(design) if errors is None else errors
    rows = []
    for group in ERROR_KEYS:
        part = errors.only(group)
        if _is_zero(part):
            continue
        res = transmission_error(design, part, model=model, combine=combine, tooth=tooth, step_deg=step_deg)
        rows.append((group, res.max_abs(), res.peak_to_peak(), res))
    rows.sort(key=lambda r: -r[1])
    return OATResult(model, combine, [r[0] for r in rows], np.array([r[1] for r in rows]),
                     np.array([r[2] for r in rows]), {r[0]: r[3] for r in rows})


def _is_zero(errors: ErrorSet) -> bool:
    return errors.wg_profile.is_zero and all(
        not np.any(getattr(errors, f)) for fields in ERROR_GROUPS.values() for f in fields if f != "wg_profile")


@dataclass
class SobolResult:
    """First- and total-order Sobol indices of a TE metric over the error groups.

    Attributes
    ----------
    groups : list of str
    S1, S1_conf, ST, ST_conf : ndarray: indices and the half-widths of their confidence intervals.
    """

    metric: str
    model: str
    combine: str
    samples: int
    evaluations: int
    confidence: float
    groups: list
    S1: np.ndarray
    S1_conf: np.ndarray
    ST: np.ndarray
    ST_conf: np.ndarray
    variance: float  # variance of the metric [rad^2]; lost_motion: [arcmin^2]

    def plot(self, fig=None):
        """Bars of S1 and ST per error group with their intervals; returns the Figure (:func:`~swingdrive.plot.tolerance_plots.plot_sobol`)."""
        from swingdrive.plot.tolerance_plots import plot_sobol

        return plot_sobol(self, fig=fig)

    def to_dict(self) -> dict:
        return {
            "method": "sobol",
            "metric": self.metric,
            "model": self.model,
            "combine": self.combine,
            "samples": self.samples,
            "evaluations": self.evaluations,
            "confidence": self.confidence,
            **({"std_arcmin": math.sqrt(self.variance)} if self.metric == "lost_motion"
               else {"std_deg": math.degrees(math.sqrt(self.variance))}),
            "indices": [
                {"group": g, "S1": s1, "S1_conf": c1, "ST": st, "ST_conf": ct}
                for g, s1, c1, st, ct in zip(self.groups, self.S1, self.S1_conf, self.ST, self.ST_conf)
            ],
        }


def sobol_indices(design, tolerances: ToleranceSpec | dict | None = None, *, samples: int = DEFAULT_SOBOL_SAMPLES,
                  seed: int = 0, model: str = "linear", combine: str = "loaded", metric: str = "peak_to_peak",
                  wg_angle=None, step_deg: float = DEFAULT_STEP_DEG, confidence: float = 0.95,
                  resamples: int = DEFAULT_RESAMPLES, load=None) -> SobolResult:
    """Sobol first- and total-order indices of a TE metric over the error groups (SALib).

    Parameters
    ----------
    design : Design
    tolerances : ToleranceSpec or dict, optional
        Default: the paper's 0.006 mm on every error.
    samples : int
        Base sample size ``N``, a power of 2; the model runs ``N (groups + 2)`` times.
    seed : int
        Seeds the scrambling of the Sobol' sequence and the bootstrap.
    model : {"linear", "paper"}
    combine : {"loaded", "rigid"}
    metric : {"peak_to_peak", "max_abs", "rms", "mean", "lost_motion"}
        Per-assembly TE metric over the grid. ``mean`` on a one-point ``wg_angle`` is the TE at
        that angle, a linear (additive) function of the groups. ``lost_motion``: the loaded drive's
        lost motion [arcmin, variance in arcmin^2] under ``load`` (a :class:`~swingdrive.load.LoadSpec`,
        default 20 N·m, rated torque = capacity) at 72 positions, solved exactly per assembly
        (:class:`swingdrive.analysis.load_tolerance.LoadedEvaluator`); ``combine`` is not used.
    wg_angle : array_like, optional
        WG angles [rad]; default one ring revolution at ``step_deg`` [deg].
    confidence : float
        Level of SALib's bootstrap confidence intervals, in (0, 1).
    resamples : int
        Bootstrap resamples.
    """
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import sobol as sobol_sample

    if not is_integer(samples) or samples < 2 or samples & (samples - 1):
        raise ConfigError(f"samples={samples!r}: must be a power of 2 >= 2 (the balance of the Sobol' sequence)")
    seed = _check_seed(seed)
    _check_confidence(confidence)
    _choice("metric", metric, METRICS + ("lost_motion",))
    if not is_integer(resamples) or resamples < 10:
        raise ConfigError(f"resamples={resamples!r}: must be an integer >= 10")
    spec = tolerance_spec_of(tolerances, design)
    names, groups = spec.uniform_layout()
    if len(set(groups)) < 2:
        raise ConfigError(f"tolerances: Sobol indices need at least two toleranced error groups, got {sorted(set(groups))}")
    problem = {"num_vars": len(names), "names": names, "bounds": [[0.0, 1.0]] * len(names), "groups": groups}
    u = sobol_sample.sample(problem, int(samples), calc_second_order=False, scramble=True, seed=seed)
    y = np.empty(u.shape[0])
    if metric == "lost_motion":
        from swingdrive.analysis.load_tolerance import LoadedEvaluator

        loaded = LoadedEvaluator(design, spec, load=load, model=model)
        rows = max(1, 40_000 // 72)
        for a in range(0, u.shape[0], rows):
            b = min(a + rows, u.shape[0])
            y[a:b] = loaded.figures(spec.from_uniform(u[a:b]) * spec.scale(), lost_motion_only=True)["lm"]
    else:
        evaluator = linear_te(design, wg_angle, model=model, combine=combine, orders=(), wg_orders=spec.wg_orders,
                              step_deg=step_deg).scaled(spec.scale())
        for a in range(0, u.shape[0], EVAL_ROWS):
            b = min(a + EVAL_ROWS, u.shape[0])
            y[a:b] = evaluator.metrics(spec.from_uniform(u[a:b]))[metric]
    res = sobol_analyze.analyze(problem, y, calc_second_order=False, num_resamples=int(resamples),
                                conf_level=confidence, seed=seed)
    from SALib.util import compute_groups_matrix

    _, order = compute_groups_matrix(groups)
    return SobolResult(metric, model, combine, int(samples), int(u.shape[0]), confidence, [str(g) for g in order],
                       np.asarray(res["S1"]), np.asarray(res["S1_conf"]), np.asarray(res["ST"]),
                       np.asarray(res["ST_conf"]), float(np.var(y)))
