"""CLI commands of the design exploration: ``optimize`` (requirement -> Pareto front) and ``sweep``."""

from __future__ import annotations

import sys
from pathlib import Path

from swingdrive.cli.common import (
    add_config_argument,
    bounded_number,
    plot_path,
    print_json,
    print_table,
)
from swingdrive.exceptions import ConfigError


def _progress(args):
    return not args.quiet and sys.stderr.isatty()


def _fmt(v):
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def cmd_optimize(args) -> int:
    """``swingdrive optimize``: NSGA-II search of a requirement's design space, Pareto front to ``--out``.

    Writes design_NNN.toml, front.csv and pareto.png. Exit 0; 2 on bad input.
    """
    from swingdrive.explore.objectives import default_objectives, parse_objectives
    from swingdrive.explore.output import (
        check_targets,
        planned_paths,
        result_json,
        write_front,
    )
    from swingdrive.explore.requirement import load_requirement
    from swingdrive.explore.search import optimize

    req = load_requirement(args.requirement)
    objectives = (parse_objectives(args.objectives, "--objectives", minimum=2) if args.objectives
                  else default_objectives())
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out={args.out!r}: is a file, expected a folder")
    if out.exists() and not args.overwrite:  # fail before the search if the folder holds our files already
        check_targets([p for p in out.iterdir() if p.name.startswith("design_") and p.suffix == ".toml"]
                      + [p for p in planned_paths(out, 0).values() if not isinstance(p, list)], False)
    res = optimize(req, objectives, generations=args.generations, population=args.population, seed=args.seed,
                   scheduler=args.scheduler, progress=_progress(args), max_designs=args.max_designs)
    paths = write_front(res, req, out, overwrite=args.overwrite)
    import re

    written = {p.name for p in paths["configs"]}
    stale = sorted(p.name for p in out.iterdir() if re.fullmatch(r"design_\d{3}\.toml", p.name) and p.name not in written)
    if stale:
        from swingdrive.cli.common import warn

        warn(f"--out={args.out!r}: {len(stale)} design file(s) of an earlier run remain ({stale[0]} ...), "
             f"not part of this front")
    doc = result_json(res, paths)
    if args.json:
        print_json(doc)
        return 0
    names = res.objectives
    rows = [[Path(p).name] + [_fmt(ev.objectives[n]) for n in names] + [ev.params["ring_teeth"], ev.params["waves"],
            ev.params["motion_law"], _fmt(ev.params["swing_coefficient"]), _fmt(ev.params["roller_radius"])]
            for p, ev in zip(paths["configs"], res.designs)]
    if res.paper.objectives:
        rows.append(["paper's drive" + ("" if res.paper.feasible else " (infeasible)")]
                    + [_fmt(res.paper.objectives[n]) for n in names]
                    + [res.paper.params[k] for k in ("ring_teeth", "waves", "motion_law")]
                    + [_fmt(res.paper.params[k]) for k in ("swing_coefficient", "roller_radius")])
    from swingdrive.explore.objectives import OBJECTIVES

    units = {n: OBJECTIVES[n] for n in names}
    print_table(rows, headers=["design"] + [f"{n} [{units[n].unit}, {units[n].sense}]" for n in names]
                + ["Zk", "Zh", "law", "A [rad]", "r [mm]"])
    print(f"{len(res.designs)} non-dominated designs (front of {res.front_size}) from {res.evaluations} evaluated "
          f"({res.archive_feasible} feasible) in {res.info['seconds']:.1f} s; written to {out}/ "
          f"(front.csv, pareto.png)")
    return 0


def cmd_sweep(args) -> int:
    """``swingdrive sweep``: objectives of a design over a one- or two-parameter grid (table, JSON, plot).

    Exit 0; 2 on bad input.
    """
    from swingdrive.config import load_config
    from swingdrive.explore.objectives import parse_objectives
    from swingdrive.explore.requirement import PAPER_FACE_WIDTH_MM, load_requirement, requirement_of_config
    from swingdrive.explore.sweep import parse_param, sweep

    plot = plot_path(args.plot)
    cfg = load_config(args.config)
    params = [parse_param(p) for p in args.param]
    metrics = parse_objectives(args.metric, "--metric", minimum=1, maximum=4)
    raw_load = cfg.load_table
    # a requirement file, else the config's own [tolerances] and [load] (rated torque, allowable pressure, material)
    req = load_requirement(args.requirement) if args.requirement else requirement_of_config(cfg.tolerances, raw_load)
    base = cfg.design.to_dict()
    base["face_width"] = float(raw_load.get("face_width", PAPER_FACE_WIDTH_MM))
    res = sweep(base, params, metrics, req, progress=_progress(args))
    if plot is not None:
        from swingdrive.plot.explore_plots import plot_sweep

        plot_sweep(res, plot)
    if args.json:
        doc = res.to_dict()
        doc["plot"] = str(plot) if plot else None
        print_json(doc)
        return 0
    import numpy as np

    names = [n for n, _ in params]
    rows = []
    for idx in np.ndindex(*res.valid.shape):
        vals = [_fmt(v[i]) for (_, v), i in zip(params, idx)]
        rows.append(vals + [_fmt(float(res.metrics[m][idx])) for m in metrics]
                    + ["yes" if res.valid[idx] else "no: " + str(np.asarray(res.reasons, dtype=object)[idx])[:60]])
    from swingdrive.explore.objectives import OBJECTIVES

    print_table(rows, headers=[f"{n} [{res.units[n]}]" for n in names] + [f"{m} [{OBJECTIVES[m].unit}]" for m in metrics]
                + ["valid"])
    return 0


def register(subparsers) -> None:
    """Add the ``optimize`` and ``sweep`` commands to ``subparsers``."""
    from swingdrive.explore.search import (
        DEFAULT_GENERATIONS,
        DEFAULT_MAX_DESIGNS,
        DEFAULT_POPULATION,
    )

    p = subparsers.add_parser("optimize", help="search a requirement's design space for the Pareto front (NSGA-II)")
    p.add_argument("requirement", nargs="?", default=None,
                   help="requirement TOML ([requirement], [bounds], ...; default: the paper's requirement)")
    p.add_argument("--objectives", default=None,
                   help="two or three of outer_diameter, undercut_margin, min_transmission_angle, te_p99, "
                        "torque_capacity, rigidity, lost_motion_p99 (default outer_diameter,torque_capacity,"
                        "lost_motion_p99)")
    p.add_argument("--generations", type=bounded_number("--generations", integer=True, minimum=1, maximum=10000),
                   default=DEFAULT_GENERATIONS, help=f"NSGA-II generations (default {DEFAULT_GENERATIONS})")
    p.add_argument("--population", type=bounded_number("--population", integer=True, minimum=4, maximum=10000),
                   default=DEFAULT_POPULATION, help=f"population size (default {DEFAULT_POPULATION})")
    p.add_argument("--seed", type=bounded_number("--seed", integer=True, minimum=0), default=1,
                   help="seed of the search (default 1)")
    p.add_argument("--max-designs", type=bounded_number("--max-designs", integer=True, minimum=1, maximum=10000),
                   default=DEFAULT_MAX_DESIGNS, help=f"designs written at most (default {DEFAULT_MAX_DESIGNS})")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for design_NNN.toml, front.csv, pareto.png")
    p.add_argument("--overwrite", action="store_true", help="replace files of an earlier run in --out")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="dask.distributed scheduler for the evaluations")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_optimize)

    p = subparsers.add_parser("sweep", help="one- or two-parameter sweep of a design's objectives")
    add_config_argument(p)
    p.add_argument("--param", action="append", required=True, metavar="NAME=LO:HI:N",
                   help="parameter and grid, e.g. swing_coefficient=0.1:0.3:21 (once or twice)")
    p.add_argument("--metric", default="outer_diameter,min_transmission_angle",
                   help="comma-separated objectives to compute (default outer_diameter,min_transmission_angle)")
    p.add_argument("--requirement", default=None, metavar="REQ.toml",
                   help="requirement giving ring_wall, Monte Carlo settings and load figures (default: paper's)")
    p.add_argument("--plot", default=None, metavar="FILE", help="line plot (1 parameter) or heat maps (2)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_sweep)
