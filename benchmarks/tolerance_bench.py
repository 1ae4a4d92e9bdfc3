"""Benchmark of the fast tolerance Monte Carlo (issue 4).

Times ``monte_carlo`` on the paper drive (all six errors at the paper's 0.006 mm, linear model,
loaded, one ring revolution at 1 deg WG steps = 2160 points, all teeth), end to end including the
influence-coefficient precomputation, and in the same process a plain float64 matrix multiply of
the same work: (samples x n_params) @ (n_params x n_phi), in the same row blocks into a reused
buffer (the best a GEMM does here). Prints

    seconds: S
    matmul_seconds: M
    fraction_of_matmul_rate: M / S      (goal >= 0.5)
    peak_memory_mib: ...                (tracemalloc peak of NumPy/Python allocations during the run)
    max_rss_mib: ...                    (the process's resident-set high-water mark)

Each timing is the best of ``--repeat`` runs: the machine is shared and single runs can stall.
``--quick`` runs 1e4 assemblies once for CI (checks that it runs, prints the same lines).

    python benchmarks/tolerance_bench.py            # 1e5 assemblies
    python benchmarks/tolerance_bench.py --quick
    python benchmarks/tolerance_bench.py --samples 2000000 --repeat 1   # memory stays bounded
"""

from __future__ import annotations

import argparse
import resource
import time
import tracemalloc

import numpy as np

from swingdrive.analysis.tolerance import fast_evaluator, linear_te, monte_carlo, tolerances_from_table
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100_000)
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
    best = best_mm = float("inf")
    res = None
    tracemalloc.start()
    for _ in range(args.repeat):
        tracemalloc.reset_peak()
        t = time.perf_counter()
        res = monte_carlo(design, spec, samples=args.samples, seed=1, step_deg=args.step_deg, combine=args.combine)
        best = min(best, time.perf_counter() - t)
        peak = tracemalloc.get_traced_memory()[1]
        best_mm = min(best_mm, plain_matmul_seconds(args.samples, ev.n_params, ev.main_T, ev.block_rows))
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    n_phi = ev.main_T.shape[1] // ev.n_drive
    print(f"samples: {args.samples}")
    print(f"grid_points: {n_phi}  params: {ev.n_params}  combine: {args.combine}  chunks: {res.info['chunks']}")
    print(f"seconds: {best:.3f}")
    print(f"assemblies_per_second: {args.samples / best:.0f}")
    print(f"matmul_seconds: {best_mm:.3f}")
    print(f"fraction_of_matmul_rate: {best_mm / best:.3f}")
    print(f"peak_memory_mib: {peak / 2**20:.1f}")
    print(f"max_rss_mib: {rss:.1f}")
    print(f"p2p_p99_arcsec: {np.quantile(res.peak_to_peak, 0.99) * 180 / np.pi * 3600:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
