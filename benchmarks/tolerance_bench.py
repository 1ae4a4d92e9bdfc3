"""Benchmark of the fast tolerance Monte Carlo (issue 4).

Times ``monte_carlo`` on the paper drive (all six errors at the paper's 0.006 mm, linear model,
loaded, one ring revolution at 1 deg WG steps = 2160 points, all teeth), end to end including the
influence-coefficient precomputation, and in the same process a plain float64 matrix multiply of
the same work: (samples x n_params) @ (n_params x n_phi), in row blocks into a reused buffer (the
evaluator's blocks or 8 MiB ones, whichever is faster: the best a GEMM does here). Prints

    seconds: S
    matmul_seconds: M
    fraction_of_matmul_rate: M / S      (goal >= 0.5)
    peak_memory_mib: ...                (tracemalloc peak of NumPy/Python allocations, a separate run)
    max_rss_mib: ...                    (the process's resident-set high-water mark, getrusage)

Each timing is the best of ``--repeat`` runs: the machine is shared and single runs can stall.
The timed runs are not traced (tracemalloc slows every allocation by ~15 %); the memory figure
comes from one more, traced run. ``--quick`` runs 1e4 assemblies once for CI (checks that it
runs, prints the same lines). Above the store limit (~5e6 assemblies) the run streams its
statistics: ``--samples 5e7`` shows that the resident memory stays bounded (< 2 GiB); the
matmul reference is then timed on 2e6 assemblies and scaled (it is linear in the count).

    python benchmarks/tolerance_bench.py            # 1e5 assemblies
    python benchmarks/tolerance_bench.py --quick
    python benchmarks/tolerance_bench.py --samples 5e7 --repeat 1   # streamed, memory stays bounded
"""

from __future__ import annotations

import argparse
import resource
import time
import tracemalloc

import numpy as np

from swingdrive.analysis.tolerance import fast_evaluator, linear_te, monte_carlo
from swingdrive.config import tolerances_from_table
from swingdrive.design import Design


def plain_matmul_seconds(samples: int, n_params: int, coeffs_T: np.ndarray, rows: int) -> float:
    z = np.random.default_rng(0).standard_normal((min(samples, 65536), n_params))
    buf = np.empty((rows, coeffs_T.shape[1]))
    t = time.perf_counter()
    done = 0
    while done < samples:
        for a in range(0, z.shape[0], rows):
            b = min(a + rows, z.shape[0], a + samples - done)
            if b <= a:
                break
            np.matmul(z[a:b], coeffs_T, out=buf[: b - a])
            done += b - a
    return time.perf_counter() - t


MATMUL_REFERENCE_MAX = 2_000_000  # assemblies of the matmul reference at most (then scaled linearly)
REFERENCE_BLOCK_MIB = 8  # [MiB] row blocks of the reference product (besides the evaluator's own)


def _count(text: str) -> int:
    value = float(text)
    if not value.is_integer() or value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive integer (e.g. 100000 or 5e7)")
    return int(value)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=_count, default=100_000, help="assemblies, e.g. 100000 or 5e7")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--step-deg", type=float, default=1.0)
    ap.add_argument("--combine", default="loaded", choices=("loaded", "rigid"))
    ap.add_argument("--quick", action="store_true", help="1e4 assemblies, one repeat (CI)")
    args = ap.parse_args(argv)
    if args.quick:
        args.samples, args.repeat = 10_000, 1
    design = Design()
    spec = tolerances_from_table(None, design)
    ev = fast_evaluator(linear_te(design, step_deg=args.step_deg, combine=args.combine), spec)
    monte_carlo(design, spec, samples=min(args.samples, 4096), seed=0, step_deg=args.step_deg,
                combine=args.combine)  # warm-up: BLAS threads, page cache
    kw = dict(samples=args.samples, seed=1, step_deg=args.step_deg, combine=args.combine)
    mm_samples = min(args.samples, MATMUL_REFERENCE_MAX)
    # the reference GEMM in the evaluator's row blocks and in 8 MiB blocks (the fastest for a threaded
    # BLAS here), whichever is faster: the Monte Carlo is compared with the best plain product
    reference_rows = sorted({ev.block_rows, max(16, REFERENCE_BLOCK_MIB * 2**20 // (8 * ev.main_T.shape[1]))})
    best = best_mm = float("inf")
    res = None
    for _ in range(args.repeat):
        t = time.perf_counter()
        res = monte_carlo(design, spec, **kw)
        best = min(best, time.perf_counter() - t)
        mm = min(plain_matmul_seconds(mm_samples, ev.n_params, ev.main_T, rows) for rows in reference_rows)
        best_mm = min(best_mm, mm * args.samples / mm_samples)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # [KiB] on Linux
    traced = min(args.samples, MATMUL_REFERENCE_MAX)  # the traced run: tracemalloc is slow on big runs
    tracemalloc.start()
    monte_carlo(design, spec, **{**kw, "samples": traced})
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    n_phi = ev.main_T.shape[1] // ev.n_drive
    summ = res.summary()["peak_to_peak_deg"]
    print(f"samples: {args.samples}")
    print(f"grid_points: {n_phi}  params: {ev.n_params}  combine: {args.combine}  chunks: {res.info['chunks']}  "
          f"product_rows: {ev.block_rows}")
    streamed = getattr(res, "streamed", False)
    print(f"streamed: {streamed}  store_limit: {res.info.get('store_limit')}")
    print(f"seconds: {best:.3f}")
    print(f"assemblies_per_second: {args.samples / best:.0f}")
    print(f"matmul_seconds: {best_mm:.3f}" + (f"  (timed on {mm_samples}, scaled)" if mm_samples < args.samples else ""))
    print(f"fraction_of_matmul_rate: {best_mm / best:.3f}")
    print(f"peak_memory_mib: {peak / 2**20:.1f}  (traced run of {traced} assemblies)")
    print(f"max_rss_mib: {rss:.1f}")
    print(f"p2p_p99_arcsec: {summ['p99'] * 3600:.3f}" +
          (f"  (resolution {summ['percentile_resolution'] * 3600:.2g})" if streamed else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
