"""Benchmark: TE of the paper drive over one ring revolution, all teeth (issue 3 speed goals).

Prints wall times of the ``linear`` and ``exact`` models at 0.1 deg WG steps (goals: < 0.5 s and
< 10 s on a 2-core machine), and, because shared machines are noisy, each time also as a multiple
of a baseline measured in the same process: a float64 512x512 matrix multiply.

    python benchmarks/te_bench.py [--quick]
"""

from __future__ import annotations

import argparse

from timing import best_of, matmul_time  # benchmarks/timing.py, beside this script

from swingdrive import PAPER_DESIGN
from swingdrive.te import paper_errors, transmission_error


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1 deg steps, one repeat (for CI)")
    args = ap.parse_args(argv)
    step = 1.0 if args.quick else 0.1
    repeat = 1 if args.quick else 3
    d, e = PAPER_DESIGN, paper_errors(PAPER_DESIGN)
    t_mm = matmul_time()
    n_points = int(round(360 * d.ratio / step)) * d.movable_teeth
    print(f"grid: one ring revolution at {step} deg WG steps, {d.movable_teeth} teeth = {n_points} tooth-points")
    print(f"baseline: 512x512 float64 matmul {t_mm * 1e3:.2f} ms ({2 * 512**3 / t_mm / 1e9:.1f} GFLOP/s)")
    for model, goal in (("linear", 0.5), ("exact", 10.0)):
        t = best_of(lambda m=model: transmission_error(d, e, model=m, combine="loaded", step_deg=step), repeat)
        print(f"{model}: {t:.3f} s (goal < {goal} s at 0.1 deg), {t / t_mm:.0f} matmul-times, "
              f"{n_points / t / 1e6:.2f} M tooth-points/s")


if __name__ == "__main__":
    main()
