"""Benchmark: the loaded drive (issue 9 speed goals), Hertz law, paper's drive.

Prints wall times of
- the full datasheet analysis: 36 WG positions x 81 torque levels (goal < 1 s), exact per-tooth TE
  of the paper's error set, plus the loaded TE over a ring revolution and the torque capacity;
- the bare equilibrium solve of the same 36 x 81 grid (error-free and with the paper's errors);
and each time also as a multiple of a baseline measured in the same process (a float64 512x512
matrix multiply), because a shared machine is noisy.

    python benchmarks/load_bench.py [--quick]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from timing import best_of, matmul_time  # benchmarks/timing.py, beside this script

from swingdrive import PAPER_DESIGN
from swingdrive.load import LoadSpec, datasheet, datasheet_positions, solve_load
from swingdrive.load.solver import solve_tooth_set, tooth_set
from swingdrive.te import paper_errors


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one repeat, 9 positions (for CI)")
    args = ap.parse_args(argv)
    repeat = 1 if args.quick else 5
    n_pos = 9 if args.quick else 36
    d = PAPER_DESIGN
    e = paper_errors(d).scaled(0.1)  # 0.6 um: an assembly without heavy preload, so the capacity search runs
    load = LoadSpec(rated_torque=100.0)
    t_mm = matmul_time()
    print(f"baseline: 512x512 float64 matmul {t_mm * 1e3:.2f} ms ({2 * 512**3 / t_mm / 1e9:.1f} GFLOP/s)")
    phi = datasheet_positions(d, n_pos)
    torques = np.linspace(-100.0, 100.0, 81)
    n = n_pos * len(torques) * d.movable_teeth
    for label, errors in (("error-free", None), ("paper errors x0.1", e)):
        ts = tooth_set(d, load, phi, errors, "exact")
        t = best_of(lambda: solve_tooth_set(ts, load, torques), repeat)
        print(f"solve {label}: {n_pos} positions x 81 torques: {t * 1e3:.1f} ms, {t / t_mm:.0f} matmul-times, "
              f"{n / t / 1e6:.2f} M tooth-solves/s")
    t = best_of(lambda: solve_load(d, load, phi, torques, e, "exact"), repeat)
    print(f"solve_load with exact per-tooth TE: {t * 1e3:.1f} ms, {t / t_mm:.0f} matmul-times")
    t = best_of(lambda: datasheet(d, load, e, "exact", wg_angle=phi), repeat)
    print(f"datasheet ({n_pos} x 81, loaded TE over a ring revolution at 1 deg, capacity): {t:.3f} s "
          f"(goal < 1 s at 36 positions), {t / t_mm:.0f} matmul-times")
    t = best_of(lambda: datasheet(d, LoadSpec(), None, "exact", wg_angle=phi), repeat)
    print(f"datasheet error-free, rated = capacity: {t:.3f} s, {t / t_mm:.0f} matmul-times")
    from swingdrive.analysis.load_tolerance import LoadedEvaluator, load_monte_carlo
    from swingdrive.analysis.tolerance import draw_assemblies
    from swingdrive.config import tolerances_from_table

    spec = tolerances_from_table(None, d)  # the paper's tolerances: 0.006 mm on every error
    n_asm = 256 if args.quick else 2048
    # before / after: the first version's cold-started solves (warm=False) against the warm start from
    # the error-free tangent state, on the same assemblies; both as matmul-times per 1e4 assemblies
    ev = LoadedEvaluator(d, spec, positions=72)
    z = draw_assemblies(spec, 1, 0, n_asm) * spec.scale()
    per = {}
    for warm in (False, True):
        t0 = time.perf_counter()
        for a in range(0, n_asm, 512):
            ev.figures(z[a:a + 512], warm=warm)
        per[warm] = (time.perf_counter() - t0) / n_asm * 1e4
    print(f"tolerance, loaded drive, figures of {n_asm} assemblies x 72 positions: before (cold start) "
          f"{per[False]:.1f} s per 1e4 = {per[False] / t_mm:.0f} matmul-times; after (warm start) {per[True]:.1f} s "
          f"per 1e4 = {per[True] / t_mm:.0f} matmul-times; speed-up {per[False] / per[True]:.2f}x")
    t0 = time.perf_counter()
    r = load_monte_carlo(d, spec, samples=n_asm, seed=1, positions=72)
    t = time.perf_counter() - t0
    print(f"tolerance, loaded drive: {n_asm} assemblies x 72 positions (lost motion, backlash, preload, loaded TE): "
          f"{t:.2f} s, {t / n_asm * 1e4:.1f} s per 1e4 assemblies (goal < 10 s), {t / t_mm / n_asm * 1e4:.0f} "
          f"matmul-times per 1e4; {r.exact_resolves} of {n_asm} re-solved exactly")

if __name__ == "__main__":
    main()
