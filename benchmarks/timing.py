"""Timing helpers shared by the benchmark scripts: best-of-N wall time, and the machine's own
matrix-multiply time as the in-process baseline that makes figures comparable on a noisy shared machine."""

from __future__ import annotations

import time

import numpy as np

MATMUL_N = 512  # float64 512x512 multiply: ~0.27 GFLOP, long enough to time, short enough to repeat


def best_of(fn, repeat):
    """Smallest wall time [s] of ``repeat`` calls of ``fn`` (the least disturbed run)."""
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def matmul_time(repeat: int = 5) -> float:
    """Best wall time [s] of one float64 ``MATMUL_N`` x ``MATMUL_N`` matrix multiply (the baseline)."""
    a = np.random.default_rng(0).standard_normal((MATMUL_N, MATMUL_N))
    return best_of(lambda: a @ a, repeat)
