"""Search the design space of a requirement for the Pareto front of valid drives (NSGA-II, pymoo).

The variables are the requirement's free design variables: the tooth-count pair (an integer index
into the requirement's acceptable ``(ring_teeth, waves)`` pairs, so that only the required ratio is
ever built), the motion law (an integer index), and the lengths and swing coefficient (reals in
their bounds). NSGA-II (Deb et al. 2002, as implemented by pymoo) evolves a population with
simulated-binary crossover and polynomial mutation; integer variables are rounded after every
variation. Constraints are handled by constraint-domination: a feasible candidate beats an
infeasible one, and two infeasible ones are ranked by their total violation, the sum of the
margins of :mod:`swingdrive.explore.objectives` divided by their scales.

Why the result is at least as good as the reference
    The initial population contains the requirement's reference design (the paper's drive for
    the paper's requirement). Every evaluated candidate is kept in an archive, and the returned
    front is the non-dominated set of all feasible candidates evaluated: it therefore always
    contains the reference or a design that dominates it, whatever crowding did to the population.

Reproducibility
    The initial population is drawn from ``numpy.random.default_rng(seed)`` and pymoo runs with
    ``seed``; evaluations are deterministic functions of the design (the Monte Carlo objectives use
    the requirement's fixed seed). The same seed gives the same front, in this process or with the
    evaluations spread on a Dask cluster (results are gathered in submission order).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field

import numpy as np

from swingdrive.exceptions import ConfigError
from swingdrive.explore.objectives import (
    MARGIN_SCALES,
    OBJECTIVES,
    Evaluation,
    evaluate,
)
from swingdrive.explore.requirement import REAL_VARIABLES, Requirement
from swingdrive.validation import is_integer, require_integer

DEFAULT_POPULATION = 40  # candidates per generation: 13 per objective, enough to spread a 3-objective front
DEFAULT_GENERATIONS = 30  # the paper requirement's front stops moving after ~20 generations (docs/design.md)
DEFAULT_MAX_DESIGNS = 40  # designs written out at most: a front larger than this is thinned evenly
INIT_TRIES = 200  # random draws per initial candidate to meet the cheap fit/swing rules (else kept as drawn)

GEOMETRIC = ("ratio", "fit_inner", "fit_outer", "swing", "roller_gap", "rod_roller", "rods_cross", "rod_wg")
DESIGNER = ("design_validation", "coverage_forward", "coverage_reverse", "undercut", "transmission_angle",
            "outer_diameter")


class InfeasibleRequirement(ConfigError):
    """No evaluated design meets the requirement; the message names the binding constraints."""


@dataclass(frozen=True)
class Space:
    """The search variables of a requirement: names, bounds, which are integers."""

    names: tuple
    lower: np.ndarray
    upper: np.ndarray
    integer: np.ndarray
    requirement: Requirement

    @classmethod
    def of(cls, req: Requirement, objectives=()) -> Space:
        """The free variables; ``face_width`` only when the loaded drive is evaluated (else it changes nothing
        and stays at the reference's value)."""
        from swingdrive.explore.objectives import uses_load

        names, lo, hi, integer = [], [], [], []
        if len(req.tooth_pairs) > 1:
            names.append("tooth_pair"), lo.append(0), hi.append(len(req.tooth_pairs) - 1), integer.append(True)
        if len(req.motion_laws) > 1:
            names.append("motion_law"), lo.append(0), hi.append(len(req.motion_laws) - 1), integer.append(True)
        for k in REAL_VARIABLES:
            a, b = req.bounds[k]
            if k == "face_width" and not uses_load(req, objectives):
                continue
            if b > a:
                names.append(k), lo.append(a), hi.append(b), integer.append(False)
        return cls(tuple(names), np.array(lo, float), np.array(hi, float), np.array(integer, bool), req)

    def decode(self, x) -> dict:
        """Candidate parameters (``Design`` keys + ``face_width``) from a variable vector."""
        req = self.requirement
        v = dict(zip(self.names, np.asarray(x, float)))
        pair = req.tooth_pairs[int(round(v.get("tooth_pair", 0)))]
        law = req.motion_laws[int(round(v.get("motion_law", 0)))]
        out = {"ring_teeth": pair[0], "waves": pair[1]}
        for k in REAL_VARIABLES:
            if k in v:
                out[k] = float(v[k])
            elif k == "face_width" and req.bounds[k][0] < req.bounds[k][1]:  # inert: the reference's, within bounds
                out[k] = float(min(max(req.reference["face_width"], req.bounds[k][0]), req.bounds[k][1]))
            else:
                out[k] = float(req.bounds[k][0])
        out.update(motion_law=law, ring_rotation=req.ring_rotation)
        return out

    def encode(self, params: dict):
        """Variable vector of ``params``, or ``None`` if they lie outside the requirement's space."""
        req = self.requirement
        pair = (int(params["ring_teeth"]), int(params["waves"]))
        if pair not in req.tooth_pairs or params["motion_law"] not in req.motion_laws:
            return None
        if params.get("ring_rotation", "same") != req.ring_rotation:
            return None
        x = []
        for name in self.names:
            if name == "tooth_pair":
                x.append(req.tooth_pairs.index(pair))
            elif name == "motion_law":
                x.append(req.motion_laws.index(params["motion_law"]))
            else:
                x.append(float(params[name]))
        for k in REAL_VARIABLES:
            a, b = req.bounds[k]
            if not a <= float(params[k]) <= b:
                return None
        return np.array(x, float)

    def repair(self, X):
        """Variable vectors brought into the space: clipped to the bounds, integer variables rounded.

        Parameters
        ----------
        X : array_like (n, n_variables)
            Rows of variables in the order of :attr:`names`, in their units (lengths [mm], the swing
            coefficient [rad], tooth pair and motion law as indices).

        Returns
        -------
        ndarray (n, n_variables)
            A new array, each value within ``[lower, upper]`` and the integer columns whole.
        """
        X = np.clip(np.asarray(X, float), self.lower, self.upper)
        X[:, self.integer] = np.round(X[:, self.integer])
        return X


def _cheap_ok(params) -> bool:
    """The two rules that need no sampling: the roller fits and the swing stays below pi."""
    rc, l = params["distribution_radius"], params["rod_length"]
    rb = params["base_radius"] + params["roller_radius"]
    if not abs(rc - l) < rb < rc + l:
        return False
    beta0 = math.acos((rc**2 + l**2 - rb**2) / (2.0 * rc * l))
    return beta0 + 2.0 * params["swing_coefficient"] < math.pi


def initial_population(space: Space, size: int, seed: int, reference: dict | None):
    """``size`` variable vectors: the reference first (if inside the space), then seeded random draws that
    meet the cheap rules (:func:`_cheap_ok`), each redrawn up to :data:`INIT_TRIES` times."""
    rng = np.random.default_rng(seed)
    rows = []
    if reference is not None:
        x = space.encode(reference)
        if x is not None:
            rows.append(x)
    while len(rows) < size:
        for _ in range(INIT_TRIES):
            x = space.repair((space.lower + rng.random(len(space.names)) * (space.upper - space.lower))[None, :])[0]
            if _cheap_ok(space.decode(x)):
                break
        rows.append(x)
    return np.array(rows)


def constraint_names(req: Requirement, objectives) -> tuple:
    """Names of the constraint margins a candidate is judged by, in the order of its constraint vector.

    Parameters
    ----------
    req : Requirement
        The requirement; its TE and lost-motion budgets add their constraints when given.
    objectives : sequence of str
        The objectives searched (names of :data:`~swingdrive.explore.objectives.OBJECTIVES`); the
        loaded-drive constraints are added when they or the requirement need the loaded drive.

    Returns
    -------
    tuple of str
        The geometric rules (:data:`GEOMETRIC`) and the designer's rules (:data:`DESIGNER`), then
        ``te_budget`` [arcsec] when the requirement has a TE budget, then ``torque`` [N·m] and, with a
        lost-motion budget, ``lost_motion_budget`` [arcmin] when the loaded drive is evaluated.
    """
    from swingdrive.explore.objectives import uses_load

    names = GEOMETRIC + DESIGNER
    if "te_p99" in objectives or req.te_budget_arcsec is not None:
        names += ("te_budget",) if req.te_budget_arcsec is not None else ()
    if uses_load(req, objectives):
        names += ("torque",) + (("lost_motion_budget",) if req.lost_motion_budget_arcmin is not None else ())
    return names


def _signs(objectives):
    return np.array([1.0 if OBJECTIVES[n].sense == "min" else -1.0 for n in objectives])


def non_dominated(F) -> np.ndarray:
    """Indices of the rows of ``F`` (all minimised) that no other row dominates."""
    F = np.asarray(F, float)
    keep = []
    for i in range(len(F)):
        le = np.all(F <= F[i], axis=1) & np.any(F < F[i], axis=1)
        if not le.any():
            keep.append(i)
    return np.array(keep, dtype=int)


def dominates_weakly(a, b) -> bool:
    """``a`` is at least as good as ``b`` in every (minimised) objective."""
    return bool(np.all(np.asarray(a) <= np.asarray(b)))


def thin_front(F, limit: int, must=()) -> np.ndarray:
    """At most ``limit`` rows of a front, spread evenly: each objective's extremes and ``must`` first,
    then repeatedly the row farthest (in objectives scaled to [0, 1]) from those already taken."""
    n = len(F)
    if n <= limit:
        return np.arange(n)
    span = np.ptp(F, axis=0)
    Z = (F - F.min(axis=0)) / np.where(span > 0, span, 1.0)
    chosen = list(dict.fromkeys([int(i) for i in must] + [int(np.argmin(F[:, k])) for k in range(F.shape[1])]))[:limit]
    dist = np.min(np.linalg.norm(Z[:, None, :] - Z[None, chosen, :], axis=-1), axis=1)
    while len(chosen) < limit:
        i = int(np.argmax(dist))
        chosen.append(i)
        dist = np.minimum(dist, np.linalg.norm(Z - Z[i], axis=-1))
    return np.array(sorted(chosen))


@dataclass
class OptimizeResult:
    """The front found for a requirement.

    Attributes
    ----------
    objectives : tuple of str
    senses : dict name -> "min" | "max"
    designs : list of Evaluation (the non-dominated feasible designs, by the first objective)
    paper : Evaluation (the paper's drive evaluated under the requirement)
    reference : Evaluation or None (the requirement's reference design, if inside its space)
    evaluations : int (candidates evaluated)
    archive_feasible : int (feasible among them)
    front_size : int (non-dominated feasible designs before thinning to ``max_designs``)
    info : dict (seed, generations, population, timings [s])
    """

    objectives: tuple
    senses: dict
    designs: list
    paper: Evaluation
    reference: Evaluation | None
    evaluations: int
    archive_feasible: int
    front_size: int
    info: dict = field(default_factory=dict)
    history: list = field(default_factory=list)  # per generation: number of feasible non-dominated designs


def _describe(name, req, best, which="best found") -> str:
    od_which = "smallest valid drive found" if which == "best found" else which
    limit = {
        "outer_diameter": f"outer diameter <= max_outer_diameter = {req.max_outer_diameter:g} mm "
                          f"({od_which}: {req.max_outer_diameter - best:.1f} mm)",
        "undercut": f"undercut margin >= min_undercut_margin = {req.min_undercut_margin:g} mm "
                    f"({which}: {req.min_undercut_margin + best:.3f} mm)",
        "transmission_angle": f"transmission angle >= min_transmission_angle = {req.min_transmission_angle:g} deg "
                              f"({which}: {req.min_transmission_angle + best:.2f} deg)",
        "te_budget": f"TE p{100 * req.yield_:g} <= te_budget_arcsec = {req.te_budget_arcsec} arcsec "
                     f"({which}: {(req.te_budget_arcsec or 0) - best:.1f} arcsec)",
        "lost_motion_budget": f"lost motion p{100 * req.yield_:g} <= lost_motion_budget_arcmin = "
                              f"{req.lost_motion_budget_arcmin} arcmin ({which}: "
                              f"{(req.lost_motion_budget_arcmin or 0) - best:.3f} arcmin)",
        "torque": f"torque capacity >= rated_torque = {req.rated_torque:g} N·m "
                  f"({which}: {req.rated_torque + best:.1f} N·m)",
    }
    if name == "ratio":
        return f"tooth counts (ring_teeth, waves) in {list(req.tooth_pairs)}"
    return limit.get(name, f"design rule {name} (best margin found: {best:.3g})")


def infeasibility_message(archive: list, req: Requirement) -> str:
    """Name the constraints that no evaluated design met (else those broken by the least-violating one)."""
    best: dict = {}
    for ev in archive:
        if ev.error is not None:
            continue
        for k, v in ev.margins.items():
            best[k] = max(best.get(k, -math.inf), v)
    never = [k for k, v in best.items() if v < 0.0]
    if not best:
        return (f"no candidate of {len(archive)} evaluated is a valid Design (every one breaks a rule of Design "
                f"validation); widen [bounds]")
    if not never:
        closest = min((ev for ev in archive if ev.error is None), key=lambda e: e.violation)
        broken = [k for k, v in closest.margins.items() if v < 0.0]
        return (f"no feasible design in {len(archive)} evaluations for the requirement: each constraint is met by "
                f"some design but never all together; the closest design breaks: "
                + "; ".join(_describe(k, req, closest.margins[k], "that design") for k in broken)
                + " (more --generations or --population, or relax these limits)")
    head = "binding constraints, met by none of the valid designs"
    return (f"no feasible design in {len(archive)} evaluations for the requirement: {head}: "
            + "; ".join(_describe(k, req, best.get(k, -math.inf)) for k in never))


def _checked_objectives(objectives, generations, population, seed, max_designs) -> tuple:
    """The objectives of :func:`optimize` (default :func:`~swingdrive.explore.objectives.default_objectives`),
    after checking the search's integer arguments (a ConfigError naming the one that breaks its rule)."""
    from swingdrive.explore.objectives import default_objectives, parse_objectives

    objectives = default_objectives() if objectives is None else parse_objectives(objectives, "objectives", minimum=2)
    for name, value, lo in (("generations", generations, 1), ("population", population, 4), ("max_designs", max_designs, 1)):
        if not is_integer(value) or value < lo:
            raise ConfigError(f"{name}={value!r}: must be an integer >= {lo}")
    require_integer(seed, "seed", minimum=0)
    return objectives


class _Archive:
    """Every candidate evaluated, by its parameters, in evaluation order; each is evaluated once.

    With a Dask ``client`` a batch is evaluated on the cluster (results gathered in submission
    order, so the numbers are those of an in-process run); else in this process, with the
    objectives' timings [s] collected in :attr:`timings`.
    """

    def __init__(self, requirement: Requirement, objectives, client=None):
        self.requirement, self.objectives, self.client = requirement, objectives, client
        self.by_key: dict = {}
        self.order: list = []
        self.timings: dict = {}

    def run_batch(self, param_list) -> list:
        """The evaluations of ``param_list`` (candidate parameter dicts), evaluating only the new ones."""
        todo = [p for p in param_list if _key(p) not in self.by_key]
        todo = list({_key(p): p for p in todo}.values())
        if self.client is not None and todo:
            futures = self.client.map(evaluate, todo, requirement=self.requirement, objectives=self.objectives,
                                      skip_infeasible=True, pure=False)
            results = self.client.gather(futures)
        else:
            results = [evaluate(p, self.requirement, self.objectives, timings=self.timings, skip_infeasible=True)
                       for p in todo]
        for p, ev in zip(todo, results):
            self.by_key[_key(p)] = ev
            self.order.append(_key(p))
        return [self.by_key[_key(p)] for p in param_list]

    def get(self, params: dict):
        """The evaluation of ``params``, ``None`` if never evaluated."""
        return self.by_key.get(_key(params))

    def evaluations(self) -> list:
        """Every evaluation, in the order the candidates were first evaluated."""
        return [self.by_key[k] for k in self.order]


def _run_nsga2(space: Space, archive: _Archive, cnames, signs, scales, *, generations: int, population: int,
               seed: int, progress: bool) -> list:
    """NSGA-II over ``space`` (pymoo), every candidate evaluated through ``archive``.

    The initial population holds the requirement's reference (:func:`initial_population`);
    objectives are minimised (``signs`` turns a maximised one round), constraints are the negated
    margins divided by their ``scales``. Returns the history: per generation, the number of
    feasible designs evaluated so far.
    """
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.callback import Callback
    from pymoo.core.problem import Problem
    from pymoo.core.repair import Repair
    from pymoo.operators.crossover.sbx import SBX
    from pymoo.operators.mutation.pm import PM
    from pymoo.optimize import minimize
    from tqdm import tqdm

    objectives = archive.objectives

    class _Problem(Problem):
        def __init__(self):
            super().__init__(n_var=len(space.names), n_obj=len(objectives), n_ieq_constr=len(cnames),
                             xl=space.lower, xu=space.upper)

        def _evaluate(self, X, out, *args, **kwargs):
            evs = archive.run_batch([space.decode(x) for x in X])
            F = np.zeros((len(evs), len(objectives)))
            G = np.zeros((len(evs), len(cnames)))
            for i, ev in enumerate(evs):
                if ev.objectives:
                    F[i] = signs * np.array([ev.objectives[n] for n in objectives])
                G[i] = [-ev.margins.get(c, 0.0) for c in cnames]
            out["F"], out["G"] = F, np.nan_to_num(G / scales, nan=1e6, posinf=1e6, neginf=-1e6)

    class _Round(Repair):
        def _do(self, problem, X, **kwargs):
            return space.repair(X)

    history = []

    class _Progress(Callback):
        def __init__(self, bar):
            super().__init__()
            self.bar = bar

        def notify(self, algorithm):
            feas = [ev for ev in archive.evaluations() if ev.feasible]
            history.append(len(feas))
            self.bar.update(1)
            self.bar.set_postfix(evaluated=len(archive.by_key), feasible=len(feas))

    X0 = initial_population(space, population, seed, dict(space.requirement.reference))
    algorithm = NSGA2(pop_size=population, sampling=X0, crossover=SBX(prob=0.9, eta=15), mutation=PM(eta=20),
                      repair=_Round(), eliminate_duplicates=True)
    with tqdm(total=generations, disable=not progress, file=sys.stderr, unit="gen", desc="optimize",
              leave=False) as bar:
        minimize(_Problem(), algorithm, ("n_gen", generations), seed=seed, callback=_Progress(bar), verbose=False)
    return history


def _front(feasible: list, objectives, signs, ref_ev, max_designs: int) -> tuple[list, int]:
    """The non-dominated designs among ``feasible`` (one per objective vector), thinned to ``max_designs``
    (keeping a design that weakly dominates the reference ``ref_ev``), by the first objective; and the
    front's size before thinning."""
    F = np.array([signs * np.array([ev.objectives[n] for n in objectives]) for ev in feasible])
    front = non_dominated(F)
    _, first = np.unique(F[front], axis=0, return_index=True)  # equal objective vectors: keep one design
    front = front[np.sort(first)]
    must = []
    if ref_ev is not None and ref_ev.feasible:
        fr = signs * np.array([ref_ev.objectives[n] for n in objectives])
        dom = [j for j, i in enumerate(front) if dominates_weakly(F[i], fr)]
        must = dom[:1]
    keep = front[thin_front(F[front], max_designs, must)]
    designs = sorted((feasible[i] for i in keep), key=lambda e: signs[0] * e.objectives[objectives[0]])
    return designs, len(front)


def _search_info(requirement: Requirement, objectives, space: Space, cnames, feasible: list, ref_ev, *,
                 seed: int, generations: int, population: int, seconds: float, timings: dict) -> dict:
    """:attr:`OptimizeResult.info`: the search's settings, its time [s], the feasible objective vectors, the limits."""
    return {"seed": seed, "generations": generations, "population": population,
            "seconds": seconds, "timings_s": timings, "variables": list(space.names),
            "constraints": list(cnames), "reference_seeded": ref_ev is not None,
            "feasible_objectives": [[ev.objectives[n] for n in objectives] for ev in feasible],
            "limits": {k: v for k, v in (("outer_diameter", requirement.max_outer_diameter),
                                         ("min_transmission_angle", requirement.min_transmission_angle),
                                         ("undercut_margin", requirement.min_undercut_margin),
                                         ("torque_capacity", requirement.rated_torque),
                                         ("te_p99", requirement.te_budget_arcsec),
                                         ("lost_motion_p99", requirement.lost_motion_budget_arcmin))
                       if v is not None and k in objectives}}


def optimize(requirement: Requirement, objectives=None, *, generations: int = DEFAULT_GENERATIONS,
             population: int = DEFAULT_POPULATION, seed: int = 1, scheduler=None, progress: bool = False,
             max_designs: int = DEFAULT_MAX_DESIGNS) -> OptimizeResult:
    """NSGA-II search for the Pareto front of a requirement.

    Parameters
    ----------
    requirement : Requirement
    objectives : sequence of str, optional
        One to three names of :data:`~swingdrive.explore.objectives.OBJECTIVES` (default
        :func:`~swingdrive.explore.objectives.default_objectives`).
    generations, population : int
        NSGA-II generations (>= 1) and population size (>= 4).
    seed : int
        Seed of the initial population and of pymoo (>= 0).
    scheduler : None, str or distributed.Client
        Evaluate each generation's candidates on a Dask cluster; same numbers as in-process.
    progress : bool
        tqdm bar over the generations on stderr.
    max_designs : int
        Designs returned at most (an even thinning of a larger front, keeping its extremes and a
        design that weakly dominates the reference).

    Raises
    ------
    InfeasibleRequirement
        No evaluated candidate meets every constraint (the message names the binding ones).
    """
    import time

    from swingdrive.design import Design

    objectives = _checked_objectives(objectives, generations, population, seed, max_designs)
    space = Space.of(requirement, objectives)
    if not space.names:
        raise ConfigError("[bounds]: every variable is fixed (lo == hi) and one tooth pair and motion law allowed; "
                          "nothing to search")
    cnames = constraint_names(requirement, objectives)
    signs = _signs(objectives)
    scales = np.array([MARGIN_SCALES.get(c, 1.0) for c in cnames])
    t_start = time.perf_counter()

    client, own = (None, False)
    if scheduler is not None:
        from swingdrive.analysis.distributed import client_for

        client, own = client_for(scheduler)
    archive = _Archive(requirement, objectives, client)
    try:
        history = _run_nsga2(space, archive, cnames, signs, scales, generations=generations, population=population,
                             seed=seed, progress=progress)
    finally:
        if own:
            client.close()
    evs = archive.evaluations()
    feasible = [ev for ev in evs if ev.feasible]
    reference = dict(requirement.reference)
    ref_ev = archive.get(space.decode(space.encode(reference))) if space.encode(reference) is not None else None
    paper_params = dict(Design().to_dict(), face_width=requirement.reference.get("face_width"))
    paper_ev = archive.get(paper_params)
    if paper_ev is None or not paper_ev.objectives:  # not evaluated, or skipped as infeasible: evaluate in full
        paper_ev = evaluate(paper_params, requirement, objectives)
    if not feasible:
        raise InfeasibleRequirement(infeasibility_message(evs, requirement))
    designs, front_size = _front(feasible, objectives, signs, ref_ev, max_designs)
    info = _search_info(requirement, objectives, space, cnames, feasible, ref_ev, seed=seed, generations=generations,
                        population=population, seconds=time.perf_counter() - t_start, timings=archive.timings)
    return OptimizeResult(tuple(objectives), {n: OBJECTIVES[n].sense for n in objectives}, designs, paper_ev, ref_ev,
                          len(evs), len(feasible), front_size, info, history)


def _key(params: dict) -> tuple:
    return tuple(sorted((k, v) for k, v in params.items()))
