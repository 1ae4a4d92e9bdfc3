"""Running tolerance studies on a Dask cluster: millions of assemblies, sweeps over designs.

The Monte Carlo of :mod:`swingdrive.analysis.tolerance` is a list of independent chunks, each a
range of assemblies whose random draws depend only on the seed and the assembly index (one PCG64
stream per block of :data:`~swingdrive.analysis.tolerance_spec.BLOCK` assemblies). A chunk computed
in this process, on a thread of a local cluster or on a remote worker is therefore the same
numbers, and the results are gathered back in chunk order. That is the contract the tests check:
a ``LocalCluster`` gives exactly the in-process result for the same seed.

Default (``scheduler=None``): chunks run in this process on one thread per core, each with a
single-threaded BLAS. A chunk is a matrix product followed by reductions and the next chunk's
random draws, which are single-threaded; with BLAS on every core they would leave a core idle
between products, with one chunk per core every core stays busy (measured on the 2-core
development machine: 0.47 s against 0.59 s for 1e5 assemblies). BLAS threads are limited with
threadpoolctl when it is installed, else through the OpenBLAS bundled with NumPy; when neither
is possible the chunks run one after another. The numbers are the same either way. With
``scheduler="tcp://host:8786"`` (or a ``distributed.Client``) the precomputed influence matrices
are scattered once to every worker and the chunks are submitted as tasks. Either way only a few
chunks per worker are in flight at a time, so a run of any size holds a bounded number of chunk
results, and a progress callback that raises stops it within about one chunk.

This module knows the chunk function only as a callable ``chunk(evaluator, spec, seed, start, stop)``
(default :func:`~swingdrive.analysis.tolerance_fast.evaluate_chunk`): the Monte Carlo
(:mod:`swingdrive.analysis.tolerance`) uses it, never the other way round. A sweep over designs on
a cluster is :func:`swingdrive.analysis.tolerance.monte_carlo_sweep`.
"""

from __future__ import annotations

import itertools
import os
import re
import sys
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from contextlib import contextmanager

from swingdrive.analysis.tolerance_fast import evaluate_chunk
from swingdrive.exceptions import ConfigError

_ADDRESS = re.compile(r"^(?:(?:tcp|tls|ws|wss|ucx)://)?(?:[A-Za-z0-9._-]+|\[[0-9A-Fa-f:]+\]):(\d{1,5})/?$")
LOCAL_SCHEDULER = "local"  # start a LocalCluster in this process (one worker per core) instead of connecting


def check_scheduler(scheduler):
    """``scheduler`` if it is ``None``, a client, ``"local"`` or a well-formed ``[tcp://]host:port``.

    Checked before any work, so that a mistyped address fails at once instead of after the
    connection timeout: :class:`ConfigError` names the value and the expected form.
    """
    if scheduler is None or not isinstance(scheduler, str):
        return scheduler
    text = scheduler.strip()
    if text == LOCAL_SCHEDULER or re.match(r"^inproc://\S+$", text):  # inproc: a cluster in this process
        return text
    m = _ADDRESS.match(text)
    if not m or not 1 <= int(m.group(1)) <= 65535:
        shown = scheduler if len(scheduler) <= 60 else scheduler[:57] + "..."
        raise ConfigError(f"scheduler={shown!r}: must be a dask.distributed address [tcp://]host:port "
                          f"(e.g. tcp://10.0.0.5:8786) or 'local' to start a local cluster here")
    return text


def client_for(scheduler):
    """A ``distributed.Client`` for ``scheduler`` and whether we own it (and must close it)."""
    from distributed import Client

    if isinstance(scheduler, Client):
        return scheduler, False
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise ConfigError(f"scheduler={scheduler!r}: must be a dask.distributed address like tcp://host:8786")
    scheduler = check_scheduler(scheduler)
    if scheduler == LOCAL_SCHEDULER:
        from distributed import LocalCluster

        cluster = LocalCluster(processes=False, dashboard_address=None)
        client = Client(cluster, set_as_default=False)
        _orig_close = client.close

        def close(*a, **k):  # the cluster is ours too
            _orig_close(*a, **k)
            cluster.close()

        client.close = close
        return client, True
    try:
        return Client(scheduler, timeout="10s", set_as_default=False), True
    except Exception as exc:  # noqa: BLE001 (OSError, TimeoutError or dask's own CommClosedError)
        raise ConfigError(f"scheduler={scheduler!r}: cannot connect to a dask.distributed scheduler ({exc})") from None


def _openblas_thread_functions():
    """``(get, set)`` of the OpenBLAS that NumPy loaded, or ``None`` (another BLAS, or not found)."""
    import ctypes

    try:
        with open("/proc/self/maps") as fh:
            paths = sorted({ln.split()[-1] for ln in fh if "openblas" in ln.split()[-1].lower() and ".so" in ln})
    except OSError:
        return None
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for prefix in ("scipy_openblas", "openblas"):
            for suffix in ("64_", ""):
                get, put = f"{prefix}_get_num_threads{suffix}", f"{prefix}_set_num_threads{suffix}"
                if hasattr(lib, get) and hasattr(lib, put):
                    return getattr(lib, get), getattr(lib, put)
    return None


@contextmanager
def single_threaded_blas():
    """Limit BLAS to one thread inside the block; yields whether the limit could be set."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        threadpool_limits = None
    if threadpool_limits is not None:
        with threadpool_limits(1, user_api="blas"):
            yield True
        return
    funcs = _openblas_thread_functions()
    if funcs is None:
        yield False
        return
    get, put = funcs
    old = int(get())
    put(1)
    try:
        yield True
    finally:
        put(old)


def in_process_workers() -> int:
    """Threads for in-process chunks: one per core available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


IN_FLIGHT_PER_WORKER = 2  # chunks queued per worker: one running, one ready, so no worker waits, and
# on a stop (an exception from on_result) at most this many chunks per worker are still computed


def progress_bar(total, enabled: bool, desc: str):
    """A tqdm bar on stderr counting ``total`` assemblies (a disabled one when ``enabled`` is false)."""
    from tqdm import tqdm

    return tqdm(total=total, disable=not enabled, file=sys.stderr, unit="asm", desc=desc, leave=False)


def map_chunks(evaluator, spec, seed: int, bounds, *, scheduler=None, progress: bool = False,
               workers: int | None = None, on_result=None, chunk=evaluate_chunk) -> list:
    """Metrics of every chunk ``(start, stop)`` in ``bounds``, in that order.

    Chunks are submitted a few at a time (:data:`IN_FLIGHT_PER_WORKER` per worker), not all at
    once: memory stays bounded by the chunks in flight, and an exception raised by ``on_result``
    (a cancelled run) stops the submission at once; the exception propagates once the chunks
    already running have finished (about one chunk's time) and the queued ones are cancelled.

    Parameters
    ----------
    evaluator : LinearTE
        The fast evaluator in the draw layout (:func:`~swingdrive.analysis.tolerance_fast.fast_evaluator`).
    spec : ToleranceSpec
    seed : int
    bounds : list of (int, int)
        Assembly ranges; every ``start`` a multiple of ``BLOCK``.
    scheduler : None, str or distributed.Client
        ``None``: in this process; otherwise a dask.distributed scheduler address or client.
    progress : bool
        tqdm bar on stderr, counting assemblies.
    workers : int, optional
        In-process threads (default :func:`in_process_workers`); 1 runs the chunks in order.
    on_result : callable, optional
        ``on_result(k, metrics)`` receives chunk ``k`` as soon as it is done (in the calling
        thread, in completion order), and the returned list holds ``None`` instead (so that a
        large run never holds its results twice).
    chunk : callable
        ``chunk(evaluator, spec, seed, start, stop)`` -> metrics of one chunk (default
        :func:`~swingdrive.analysis.tolerance_fast.evaluate_chunk`); on a cluster it must be
        importable by the workers (a module-level function).
    """
    keep = (lambda k, r: r) if on_result is None else (lambda k, r: on_result(k, r))
    total = sum(b - a for a, b in bounds)
    out = [None] * len(bounds)
    with progress_bar(total, progress, "Monte Carlo") as bar:
        def take(k, result):
            out[k] = keep(k, result)
            bar.update(bounds[k][1] - bounds[k][0])

        if scheduler is None:
            workers = in_process_workers() if workers is None else int(workers)
            if workers > 1 and len(bounds) > 1:
                with single_threaded_blas() as limited:
                    if limited:
                        _threads(chunk, evaluator, spec, seed, bounds, workers, take)
                        return out
            for k, (a, b) in enumerate(bounds):
                take(k, chunk(evaluator, spec, seed, a, b))
            return out
        client, owned = client_for(scheduler)
        try:
            with client.as_current():
                _dask(client, chunk, evaluator, spec, seed, bounds, take)
            return out
        finally:
            if owned:
                client.close()


def _threads(chunk, evaluator, spec, seed, bounds, workers, take):
    """Chunks on a thread pool, a bounded number in flight; ``take(k, result)`` in this thread."""
    pool = ThreadPoolExecutor(workers)
    pending = {}
    todo = iter(enumerate(bounds))
    try:
        def submit(n):
            for k, (a, b) in itertools.islice(todo, n):
                pending[pool.submit(chunk, evaluator, spec, seed, a, b)] = k

        submit(IN_FLIGHT_PER_WORKER * workers)
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                k = pending.pop(fut)
                take(k, fut.result())
            submit(len(finished))
    finally:  # on an exception: drop the queued chunks, wait for the running ones (< one chunk each)
        pool.shutdown(wait=True, cancel_futures=True)


def _dask(client, chunk, evaluator, spec, seed, bounds, take):
    """Chunks as dask tasks, a bounded number in flight (per worker thread of the cluster)."""
    from distributed import as_completed

    ev, sp = client.scatter([evaluator, spec], broadcast=True)
    threads = max(1, sum(client.nthreads().values()))
    todo = iter(enumerate(bounds))
    pending = {}  # future key -> (chunk index, future)

    def submit(n):
        futs = []
        for k, (a, b) in itertools.islice(todo, n):
            f = client.submit(chunk, ev, sp, seed, a, b, pure=False)
            pending[f.key] = (k, f)
            futs.append(f)
        return futs

    queue = as_completed(submit(IN_FLIGHT_PER_WORKER * threads))
    try:
        for fut in queue:
            k, _ = pending.pop(fut.key)
            take(k, fut.result())
            fut.release()
            for f in submit(1):
                queue.add(f)
    except BaseException:  # a stop: the tasks still queued or running are cancelled
        queue.clear()
        client.cancel([f for _, f in pending.values()])
        raise

