"""Benchmark of the design search (issue 12): ``swingdrive optimize`` on the paper's requirement.

Runs :func:`swingdrive.explore.search.optimize` with the default objectives (outer diameter, torque
capacity, lost motion p99 when the loaded-drive model is installed; else the three kinematic ones),
the default population and generations, in this process, and prints

    seconds: S                           (whole search, goal < 120 s on the 2-core machine)
    evaluations: N                        (distinct candidates evaluated)
    evaluations_per_second: N / S
    share_kinematic / share_load / share_load_monte_carlo / share_monte_carlo: fraction of the
        evaluation time in each stage (the design rules and geometry; the error-free loaded drive;
        the lost-motion sample of toleranced assemblies; the TE Monte Carlo)
    design_summary_seconds: B             (baseline measured in this process: one `swingdrive design`
                                           summary of the paper drive)
    evaluation_over_design_summary: (S / N) / B
    front_size, feasible

    python benchmarks/explore_bench.py                 # default run
    python benchmarks/explore_bench.py --quick         # 2 generations of 8, for CI
    python benchmarks/explore_bench.py --objectives outer_diameter,te_p99 --generations 10
"""

from __future__ import annotations

import argparse
import time


def main(argv=None) -> int:
    from swingdrive.design import Design
    from swingdrive.explore.objectives import default_objectives, parse_objectives
    from swingdrive.explore.requirement import paper_requirement
    from swingdrive.explore.search import (
        DEFAULT_GENERATIONS,
        DEFAULT_POPULATION,
        optimize,
    )
    from swingdrive.kinematics import design_summary

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--objectives", default=None)
    ap.add_argument("--generations", type=int, default=None)
    ap.add_argument("--population", type=int, default=None)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    gens = args.generations or (2 if args.quick else DEFAULT_GENERATIONS)
    pop = args.population or (8 if args.quick else DEFAULT_POPULATION)
    names = parse_objectives(args.objectives, minimum=2) if args.objectives else default_objectives()
    req = paper_requirement()
    d = Design()
    design_summary(d)
    t = time.perf_counter()
    reps = 5
    for _ in range(reps):
        design_summary(d)
    base = (time.perf_counter() - t) / reps
    t = time.perf_counter()
    res = optimize(req, names, generations=gens, population=pop, seed=args.seed)
    seconds = time.perf_counter() - t
    timings = res.info["timings_s"]
    total = sum(timings.values()) or 1.0
    n = res.evaluations
    print(f"objectives: {','.join(names)}")
    print(f"generations: {gens}  population: {pop}")
    print(f"seconds: {seconds:.2f}")
    print(f"evaluations: {n}")
    print(f"evaluations_per_second: {n / seconds:.1f}")
    for stage in ("kinematic", "load", "load_monte_carlo", "monte_carlo"):
        print(f"share_{stage}: {timings.get(stage, 0.0) / total:.3f}")
    print(f"search_overhead_share: {max(0.0, seconds - total) / seconds:.3f}")
    print(f"design_summary_seconds: {base:.4f}")
    print(f"evaluation_over_design_summary: {seconds / n / base:.2f}")
    print(f"feasible: {res.archive_feasible}  front_size: {res.front_size}  designs: {len(res.designs)}")
    print("paper: " + ", ".join(f"{k}={v:.4g}" for k, v in res.paper.objectives.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
