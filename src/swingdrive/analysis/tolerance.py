"""From tolerances to the distribution of transmission error over many built drives.

The question an engineer asks before releasing drawings: if every part is made anywhere inside
its tolerance, how much TE will the drives we build show, and what fraction of them meets the
accuracy budget? This module answers it by Monte Carlo over assemblies (:func:`monte_carlo`,
settings in :class:`MonteCarloOptions`), and is the public face of the stages it runs:

1. :mod:`~swingdrive.analysis.tolerance_spec`: what a tolerance means (:class:`ToleranceSpec`,
   the draw laws) and the reproducible random streams (:func:`draw_assemblies`, one PCG64 stream
   per :data:`BLOCK` of assemblies);
2. :mod:`~swingdrive.analysis.tolerance_fast`: the fast evaluator (:func:`linear_te`): a chunk of
   assemblies is one matrix product with the design's influence coefficients; the slow
   per-assembly path (:func:`direct_metrics`) for ``model="exact"`` and the checks;
3. :mod:`~swingdrive.analysis.tolerance_stats`: percentiles with exact bootstrap intervals, the
   yield with a Wilson interval;
4. :mod:`~swingdrive.analysis.tolerance_stream`: bounded memory at any sample count (mergeable
   accumulators and a fine histogram above ``store_limit``), CSV rows chunk by chunk;
5. :mod:`~swingdrive.analysis.tolerance_result`: :class:`ToleranceResult`, the summary, plot and rows.

This module runs them: the options checked once, the chunks sized from a memory budget and
computed in this process or on a dask.distributed cluster (:mod:`swingdrive.analysis.distributed`)
and consumed in assembly order, so a run's numbers do not depend on the chunking, the scheduler or
the number of workers. Every public name of the stages is importable from here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from swingdrive.analysis.defaults import DEFAULT_SAMPLES
from swingdrive.analysis.distributed import check_scheduler, map_chunks, progress_bar
from swingdrive.analysis.tolerance_fast import (
    DEFAULT_CHUNK_MIB,
    DEFAULT_STEP_DEG,
    MAX_CHUNK,
    MC_COMBINES,
    METRICS,
    MODES,
    PRODUCT_BLOCK_MIB,
    LinearTE,
    check_orders,
    chunk_size,
    default_orders,
    direct_metrics,
    evaluate_chunk,
    fast_evaluator,
    linear_te,
    te_metrics,
    wg_grid,
)
from swingdrive.analysis.tolerance_result import ToleranceResult
from swingdrive.analysis.tolerance_spec import (
    BLOCK,
    DISTRIBUTIONS,
    NORMAL_SIGMAS,
    ToleranceItem,
    ToleranceSpec,
    block_rng,
    default_tolerance_spec,
    draw_assemblies,
    tolerance_spec_of,
)
from swingdrive.analysis.tolerance_stats import (
    DEFAULT_CONFIDENCE,
    MAX_SAMPLES,
    QUANTILES,
    check_confidence,
    check_samples,
    check_seed,
    check_spec,
    distribution_summary,
    quantile_ci,
    wilson_interval,
    yield_estimate,
)
from swingdrive.analysis.tolerance_stream import (
    HIST_BINS,
    HIST_PAD,
    PILOT_SAMPLES,
    STORE_MIB,
    CsvRows,
    StreamStats,
    csv_rows,
    store_limit_default,
    stream_chunks,
)
from swingdrive.exceptions import ConfigError
from swingdrive.validation import check_choice as _choice

__all__ = [
    "BLOCK", "DEFAULT_CHUNK_MIB", "DEFAULT_CONFIDENCE", "DEFAULT_STEP_DEG", "DISTRIBUTIONS", "HIST_BINS", "HIST_PAD",
    "MAX_CHUNK", "MAX_SAMPLES", "MC_COMBINES", "METRICS", "MODES", "NORMAL_SIGMAS", "PILOT_SAMPLES",
    "PRODUCT_BLOCK_MIB", "QUANTILES", "STORE_MIB", "Cancelled", "CsvRows", "LinearTE", "MonteCarloOptions",
    "StreamStats", "ToleranceItem", "ToleranceResult", "ToleranceSpec", "block_rng", "check_confidence",
    "check_orders", "check_samples", "check_seed", "check_spec", "chunk_size", "default_orders",
    "default_tolerance_spec", "direct_metrics", "distribution_summary", "draw_assemblies", "evaluate_chunk",
    "exact_comparison", "fast_evaluator", "linear_te", "monte_carlo", "monte_carlo_sweep", "quantile_ci",
    "store_limit_default", "te_metrics", "tolerance_spec_of", "wg_grid", "wilson_interval", "yield_estimate",
]


class Cancelled(Exception):
    """Raised by a progress ``callback`` of :func:`monte_carlo` to stop a run (any exception does)."""


@dataclass(frozen=True)
class MonteCarloOptions:
    """Settings of a tolerance Monte Carlo (:func:`monte_carlo`), checked when the object is made.

    Every field has the default :func:`monte_carlo` uses; a copy with some fields changed is
    ``dataclasses.replace(options, samples=10**6)`` (checked again). The checks name the field,
    the value and the rule (:class:`~swingdrive.exceptions.ConfigError`). The fields whose rule
    depends on the design and its WG grid (``wg_angle``, ``step_deg``, ``orders``, ``chunk_mib``)
    are checked when the grid is built, at the start of the run.

    Parameters
    ----------
    samples : int
        Number of assemblies (>= 1, at most :data:`MAX_SAMPLES`).
    seed : int
        Seed of the random streams (>= 0); equal seeds give equal assemblies.
    model : {"linear", "paper", "exact"}
        ``exact`` evaluates every assembly with the Newton solver: slow, for small samples.
    combine : {"loaded", "rigid"}
    wg_angle : array_like, optional
        WG angles [rad]; default one ring revolution at ``step_deg``.
    step_deg : float
        WG step [deg] of the default grid (:data:`DEFAULT_STEP_DEG`).
    orders : sequence of int, optional
        Orders per ring revolution to report (default 1 and ``Zk``, :func:`default_orders`).
    chunk_mib : float
        Memory budget of one chunk's working arrays [MiB] (:data:`DEFAULT_CHUNK_MIB`).
    progress : bool
        tqdm progress bar on stderr.
    scheduler : None, str or distributed.Client
        ``None`` runs in this process; an address or a client sends the chunks to a
        dask.distributed cluster (:mod:`swingdrive.analysis.distributed`). Same numbers either way.
    exact_check : int
        Re-evaluate the first ``exact_check`` assemblies with ``model="exact"`` and store the
        comparison in ``info["exact_check"]`` (first-order models only; 0: none).
    callback : callable, optional
        ``callback(done, total)`` after every chunk (every assembly with ``exact``), in the calling
        thread. An exception it raises (e.g. :class:`Cancelled`) stops the run within about one
        chunk per worker and propagates.
    spec_rad : float, optional
        Peak-to-peak budget [rad]: the yield is counted during the run (a streamed run can report
        its yield for this budget only) and is the default of :meth:`ToleranceResult.summary`.
    csv : path, optional
        Write one row per assembly (:class:`CsvRows`, values in arcsec) as the chunks arrive, in
        assembly order.
    store_limit : int, optional
        Keep per-assembly arrays up to this many samples (default :func:`store_limit_default`,
        :data:`STORE_MIB` of arrays). Above it the run *streams*: the result keeps mergeable
        accumulators (:class:`StreamStats`) instead, so memory stays bounded at any sample count;
        mean, std, min, max and the yield are exact, percentiles known within
        ``percentile_resolution``. The ``exact`` model always stores.
    """

    samples: int = DEFAULT_SAMPLES
    seed: int = 0
    model: str = "linear"
    combine: str = "loaded"
    wg_angle: Any = None
    step_deg: float = DEFAULT_STEP_DEG
    orders: Any = None
    chunk_mib: float = DEFAULT_CHUNK_MIB
    progress: bool = False
    scheduler: Any = None
    exact_check: int = 0
    callback: Callable | None = None
    spec_rad: float | None = None
    csv: Any = None
    store_limit: int | None = None

    def __post_init__(self):
        def put(name, value):  # a frozen dataclass: the checked value replaces the given one
            object.__setattr__(self, name, value)

        put("samples", check_samples(self.samples))
        put("seed", check_seed(self.seed))
        _choice("model", self.model, MODES)
        _choice("combine", self.combine, MC_COMBINES)
        put("exact_check", check_samples(self.exact_check, "exact_check") if self.exact_check else 0)
        if self.spec_rad is not None:
            put("spec_rad", check_spec(self.spec_rad))
        if self.callback is not None and not callable(self.callback):
            raise ConfigError(f"callback={self.callback!r}: must be callable as callback(done, total)")
        if self.store_limit is not None:
            put("store_limit", check_samples(self.store_limit, "store_limit"))
        # a malformed address fails now, not after the connection timeout
        put("scheduler", check_scheduler(self.scheduler))


_OPTION_FIELDS = frozenset(f.name for f in fields(MonteCarloOptions))


def _options_of(options, overrides: dict) -> MonteCarloOptions:
    """``options`` (default :class:`MonteCarloOptions`) with the fields of ``overrides`` replaced."""
    for name in overrides:
        if name not in _OPTION_FIELDS:
            raise TypeError(f"monte_carlo() got an unexpected keyword argument {name!r}")
    if options is None:
        return MonteCarloOptions(**overrides)
    if not isinstance(options, MonteCarloOptions):
        raise ConfigError(f"options={type(options).__name__}: give a MonteCarloOptions or None")
    return replace(options, **overrides) if overrides else options


def monte_carlo(design, tolerances: ToleranceSpec | None = None, options: MonteCarloOptions | None = None,
                **overrides) -> ToleranceResult:
    """Distribution of TE metrics over ``options.samples`` assemblies built to ``tolerances``.

    Parameters
    ----------
    design : Design
    tolerances : ToleranceSpec, optional
        Parsed tolerances (:func:`swingdrive.config.tolerances_from_table`); default the paper's
        0.006 mm on each error (:func:`default_tolerance_spec`).
    options : MonteCarloOptions, optional
        The run's settings (sample count, seed, model, grid, memory, scheduler, budget, output);
        default ``MonteCarloOptions()``.
    **overrides
        Fields of :class:`MonteCarloOptions` given by name, replacing those of ``options``:
        ``monte_carlo(design, spec, samples=10**5, seed=1)``.

    Returns
    -------
    ToleranceResult
        The metrics of every assembly [rad] (or, above ``store_limit``, their accumulators) and
        the settings; ``info`` holds the chunking, the store limit and the exact check, if any.
    """
    opts = _options_of(options, overrides)
    spec = tolerance_spec_of(tolerances, design)
    phi, full_rev = wg_grid(design, opts.wg_angle, opts.step_deg)
    grid = None if full_rev else phi  # the angles given, or None for the default revolution
    if opts.model == "exact":
        res = _monte_carlo_direct(design, spec, opts, grid)
        res.info["spec_rad"] = opts.spec_rad
        if opts.csv is not None:
            res.write_csv(opts.csv)
        return res
    return _monte_carlo_fast(design, spec, opts, grid)


def _monte_carlo_fast(design, spec, opts: MonteCarloOptions, grid) -> ToleranceResult:
    """A first-order model: chunks of matrix products, stored or streamed (:func:`monte_carlo`)."""
    samples, seed = opts.samples, opts.seed
    evaluator = fast_evaluator(linear_te(design, grid, model=opts.model, combine=opts.combine, orders=opts.orders,
                                         wg_orders=spec.wg_orders, step_deg=opts.step_deg), spec)
    size = chunk_size(evaluator, opts.chunk_mib)
    no = len(evaluator.orders)
    rigid = opts.combine == "rigid"
    limit = store_limit_default(no, rigid) if opts.store_limit is None else opts.store_limit
    info = {"chunk_size": size, "step_deg": opts.step_deg if grid is None else None, "store_limit": limit,
            "spec_rad": opts.spec_rad}
    # the chunk function is looked up here, at run time: the one name every chunk of the run goes through
    run = _ChunkRunner(evaluate_chunk, evaluator, spec, seed, size, opts.scheduler, samples, opts.progress,
                       opts.callback)
    with run, csv_rows(opts.csv, evaluator.orders, rigid) as rows:
        if samples <= limit:
            m = {k: np.empty(samples) for k in METRICS}
            m["orders"] = np.empty((samples, no))
            m["jam"] = np.empty(samples, dtype=bool) if rigid else None

            def store(a, b, part):  # fill the result arrays as chunks arrive: results are never held twice
                for key, arr in m.items():
                    if arr is not None:
                        arr[a:b] = part[key]
                rows.write(a, part)

            run.chunks(0, samples, store)
            acc = None
        else:
            acc = stream_chunks(run, samples, opts.spec_rad, rigid, rows)
            m = dict.fromkeys(METRICS + ("orders", "jam"))
            info["histogram_passes"] = run.passes
    info["chunks"] = run.count
    result = ToleranceResult(opts.model, opts.combine, samples, seed, evaluator.orders, m["peak_to_peak"],
                             m["max_abs"], m["rms"], m["mean"], m["orders"], m["jam"], spec, info, acc)
    if opts.exact_check:
        fast = None if acc is None else evaluate_chunk(evaluator, spec, seed, 0, min(opts.exact_check, samples))
        result.info["exact_check"] = exact_comparison(design, spec, result, opts.exact_check, wg_angle=grid,
                                                      step_deg=opts.step_deg, fast=fast)
    return result


class _ChunkRunner:
    """Runs assembly ranges in chunks (:func:`~swingdrive.analysis.distributed.map_chunks` of ``chunk``) and
    hands each chunk to a consumer in assembly order, counting progress for the bar and the callback."""

    def __init__(self, chunk, evaluator, spec, seed, size, scheduler, samples, progress, callback):
        self.chunk = chunk
        self.evaluator, self.spec, self.seed, self.size, self.scheduler = evaluator, spec, seed, size, scheduler
        self.total, self.done, self.count, self.passes = samples, 0, 0, 1
        self.samples = samples
        self.callback = callback
        self.bar = progress_bar(samples, progress, "Monte Carlo")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.bar.close()
        return False

    def restart(self):
        """A second pass over every assembly: progress goes on to twice the sample count."""
        self.passes += 1
        self.total += self.samples
        self.bar.total = self.total
        self.bar.refresh()

    def chunks(self, start, stop, consume):
        """Chunks of ``start .. stop-1``; ``consume(a, b, metrics)`` for each, in assembly order."""
        bounds = [(s, min(s + self.size, stop)) for s in range(start, stop, self.size)]
        self.count += len(bounds)
        waiting, nxt = {}, [0]

        def on_result(k, part):
            waiting[k] = part  # chunks may finish out of order; they are consumed in order
            while nxt[0] in waiting:
                a, b = bounds[nxt[0]]
                consume(a, b, waiting.pop(nxt[0]))
                nxt[0] += 1
            n = bounds[k][1] - bounds[k][0]
            self.done += n
            self.bar.update(n)
            if self.callback is not None:
                self.callback(self.done, self.total)

        map_chunks(self.evaluator, self.spec, self.seed, bounds, scheduler=self.scheduler, on_result=on_result,
                   chunk=self.chunk)


def _monte_carlo_direct(design, spec, opts: MonteCarloOptions, wg_angle) -> ToleranceResult:
    """``model="exact"``: every assembly through the full model (:func:`direct_metrics`), in order."""
    samples, seed, model, combine, step_deg = opts.samples, opts.seed, opts.model, opts.combine, opts.step_deg
    phi, full_rev = wg_grid(design, wg_angle, step_deg)
    orders = opts.orders
    if orders is None:
        orders = default_orders(design) if full_rev else ()
    orders = check_orders(orders, phi.size)  # the same rule as the fast path, before any work
    scale = spec.scale()
    z = draw_assemblies(spec, seed, 0, samples) * scale
    rows = []
    with progress_bar(samples, opts.progress, f"{model} TE") as bar:
        for i in range(samples):
            rows.append(direct_metrics(design, spec, z[i], model=model, combine=combine, wg_angle=wg_angle,
                                       step_deg=step_deg, orders=orders))
            bar.update(1)
            if opts.callback is not None:
                opts.callback(i + 1, samples)
    get = lambda k: np.array([r[k] for r in rows])  # noqa: E731
    jam = get("jam").astype(bool) if combine == "rigid" else None
    return ToleranceResult(model, combine, samples, seed, orders, get("peak_to_peak"), get("max_abs"), get("rms"),
                           get("mean"), np.stack([r["orders"] for r in rows]), jam, spec, {"step_deg": step_deg})


def exact_comparison(design, spec, result: ToleranceResult, count: int, *, wg_angle=None,
                     step_deg=DEFAULT_STEP_DEG, fast: dict | None = None) -> dict:
    """Evaluate the first ``count`` assemblies of ``result`` with the exact model and compare.

    Returns the exact and fast peak-to-peak values [rad] and the largest differences, absolute
    [rad] and relative to the fast peak-to-peak. The first-order models differ from the exact one
    by terms of second order in the errors (MODEL.md sect. 6), so for micrometre tolerances the
    relative difference should be of the order of the tolerance over the drive's dimensions.
    ``fast``: the fast metrics of those assemblies when ``result`` is streamed (no arrays).
    """
    count = min(check_samples(count, "exact_check"), result.samples)
    z = draw_assemblies(spec, result.seed, 0, count) * spec.scale()
    exact = [direct_metrics(design, spec, z[i], model="exact", combine=result.combine, wg_angle=wg_angle,
                            step_deg=step_deg, orders=()) for i in range(count)]
    ex_p2p = np.array([e["peak_to_peak"] for e in exact])
    ex_max = np.array([e["max_abs"] for e in exact])
    if fast is None:
        fast_p2p, fast_max = result.peak_to_peak[:count], result.max_abs[:count]
    else:
        fast_p2p, fast_max = fast["peak_to_peak"][:count], fast["max_abs"][:count]
    d = np.abs(ex_p2p - fast_p2p)
    return {
        "samples": count,
        "model": result.model,
        "exact_peak_to_peak_rad": ex_p2p,
        "fast_peak_to_peak_rad": fast_p2p,
        "max_abs_diff_peak_to_peak_deg": float(np.degrees(d.max())),
        "max_rel_diff_peak_to_peak": float((d / fast_p2p).max()),
        "max_abs_diff_max_abs_deg": float(np.degrees(np.abs(ex_max - fast_max).max())),
    }


def monte_carlo_sweep(designs, tolerances=None, *, scheduler=None, **kwargs) -> list:
    """:func:`monte_carlo` for each design of a sweep.

    Each design gets the same seed, hence the same standardised assemblies (common random numbers:
    differences between designs are not sampling noise). ``tolerances`` is a function
    ``design -> ToleranceSpec`` (e.g. ``lambda d: tolerances_from_table(table, d)``: a spec is laid out
    for one design's teeth) or ``None`` for the paper's tolerances; ``kwargs`` are fields of
    :class:`MonteCarloOptions`. ``scheduler`` (a dask.distributed address or client) runs every
    design's chunks on that cluster.
    """
    return [monte_carlo(d, tolerances(d) if tolerances else None, scheduler=scheduler, **kwargs) for d in designs]
