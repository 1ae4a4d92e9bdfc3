"""Writing a front: one ready-to-use config per design, a CSV of objectives and margins, a JSON document.

Each ``design_NNN.toml`` is a config that every ``swingdrive`` command reads (``[design]``, the
requirement's ``[tolerances]`` so that ``swingdrive tolerance`` reproduces the TE objective, and
``[load]`` with the face width and the requirement's load figures when the loaded-drive model is
installed). Floats are written with ``repr``, which round-trips exactly: a design read back is the
design that was evaluated, bit for bit.

Nothing existing is overwritten unless asked: every target is checked before the first file is
written, so a refused run leaves the folder as it was.
"""

from __future__ import annotations

import math
from pathlib import Path

from swingdrive.exceptions import ConfigError


def toml_dumps(tables: dict, header: str = "") -> str:
    """A TOML document of top-level tables headed by ``header`` as comments (:func:`swingdrive.io.toml_text.dumps_config`)."""
    from swingdrive.io.toml_text import dumps_config

    return dumps_config(tables, header)


def load_section_supported() -> bool:
    """True if the config layer knows a ``[load]`` section (the loaded-drive model is installed)."""
    from swingdrive.config import SECTIONS

    return "load" in SECTIONS


def design_tables(params: dict, requirement) -> dict:
    """The config tables of a candidate under a requirement."""
    from swingdrive.design import Design

    tables = {"design": {k: params[k] for k in Design.keys()}}
    if requirement.tolerances:
        tables["tolerances"] = dict(requirement.tolerances)
    if load_section_supported():
        load = dict(requirement.load)
        load.update(face_width=float(params["face_width"]), rated_torque=float(requirement.rated_torque),
                    allowable_pressure=float(requirement.allowable_pressure))
        load.setdefault("torque", float(requirement.rated_torque))
        tables["load"] = load
    return tables


def design_config_text(ev, requirement, objectives, index: int | None = None) -> str:
    """The TOML text of one evaluated design's config, headed by a comment with its objective values.

    Parameters
    ----------
    ev : Evaluation
        The evaluated design (its ``params`` become the ``[design]`` table, lengths in [mm], angles in [rad]).
    requirement : Requirement
        Supplies the ``[tolerances]`` and ``[load]`` tables (face width [mm], rated torque [N·m],
        allowable pressure [MPa]).
    objectives : sequence of str
        Names of the objectives listed in the header, each with its unit.
    index : int, optional
        1-based position on the Pareto front, shown in the header as ``design NNN``.
    """
    what = f"design {index:03d} of the Pareto front" if index is not None else "design"
    lines = [f"{what} (swingdrive optimize); objectives:"]
    from swingdrive.explore.objectives import OBJECTIVES

    lines += [f"  {n} = {ev.objectives[n]:.6g} {OBJECTIVES[n].unit} ({OBJECTIVES[n].sense})" for n in objectives]
    if not load_section_supported():
        lines.append(f"  face_width = {ev.params['face_width']!r} mm (no [load] section in this version)")
    return toml_dumps(design_tables(ev.params, requirement), "\n".join(lines))


def planned_paths(out_dir: Path, n: int) -> dict:
    """The files a front of ``n`` designs would be written to: ``configs`` (list), ``csv`` and ``plot``."""
    return {"configs": [out_dir / f"design_{i + 1:03d}.toml" for i in range(n)], "csv": out_dir / "front.csv",
            "plot": out_dir / "pareto.png"}


def check_targets(paths, overwrite: bool, option: str = "--out") -> None:
    """Refuse (before writing anything) if a target exists and ``overwrite`` is not set."""
    existing = [p for p in paths if p.exists()]
    if existing and not overwrite:
        names = ", ".join(p.name for p in existing[:3]) + (" ..." if len(existing) > 3 else "")
        raise ConfigError(f"{option}={str(existing[0].parent)!r}: would overwrite {len(existing)} existing file(s) "
                          f"({names}); choose another folder or pass --overwrite")
    for p in existing:
        if p.is_dir():
            raise ConfigError(f"{option}: {str(p)!r} is a directory")


def write_front(result, requirement, out_dir, *, overwrite: bool = False, plot: bool = True) -> dict:
    """Write ``design_NNN.toml``, ``front.csv`` and (``plot``) ``pareto.png`` into ``out_dir``.

    Returns the paths written (``configs``, ``csv``, ``plot``).
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError(f"out_dir={str(out_dir)!r}: is a file, expected a folder")
    paths = planned_paths(out_dir, len(result.designs))
    targets = paths["configs"] + [paths["csv"]] + ([paths["plot"]] if plot else [])
    if out_dir.exists():
        check_targets(targets, overwrite)
    else:
        try:
            out_dir.mkdir(parents=True)
        except OSError as exc:
            raise ConfigError(f"out_dir={str(out_dir)!r}: cannot create the folder ({exc.strerror or exc})") from None
    for i, (ev, path) in enumerate(zip(result.designs, paths["configs"])):
        path.write_text(design_config_text(ev, requirement, result.objectives, i + 1), encoding="utf-8")
    write_csv(result, paths["csv"], [p.name for p in paths["configs"]])
    if plot:
        from swingdrive.plot.explore_plots import plot_pareto

        plot_pareto(result, paths["plot"])
    else:
        paths["plot"] = None
    return paths


def write_csv(result, path, names) -> None:
    """One row per design: config name, variables, objectives (with units) and margins."""
    from swingdrive.explore.objectives import OBJECTIVES
    from swingdrive.explore.requirement import REAL_VARIABLES, VARIABLE_UNITS

    margin_names = list(result.designs[0].margins) if result.designs else []
    var = ["ring_teeth", "waves", "motion_law"] + list(REAL_VARIABLES)
    header = (["config"] + [f"{v} [{VARIABLE_UNITS.get(v, '-')}]" if v != "motion_law" else v for v in var]
              + [f"{n} [{OBJECTIVES[n].unit}]" for n in result.objectives] + [f"margin_{m}" for m in margin_names])
    from swingdrive.io.tables import write_csv as write_rows

    write_rows(path, header, ([name] + [ev.params[v] for v in var] + [repr(ev.objectives[n]) for n in result.objectives]
                              + [repr(ev.margins.get(m, math.nan)) for m in margin_names]
                              for name, ev in zip(names, result.designs)))


def result_json(result, paths: dict | None = None) -> dict:
    """The document of ``swingdrive optimize --json``:
    ``{"senses", "designs": [{"config", "objectives", "margins"}], "paper": {"objectives"}, ...}``."""
    configs = paths["configs"] if paths else [None] * len(result.designs)
    return {
        "senses": dict(result.senses),
        "designs": [{"config": str(c) if c is not None else None, "objectives": dict(ev.objectives),
                     "margins": dict(ev.margins), "params": dict(ev.params)} for c, ev in zip(configs, result.designs)],
        "paper": {"objectives": dict(result.paper.objectives), "feasible": result.paper.feasible,
                  "margins": dict(result.paper.margins)},
        "evaluations": result.evaluations, "feasible_evaluations": result.archive_feasible,
        "front_size": result.front_size, "csv": str(paths["csv"]) if paths else None,
        "plot": str(paths["plot"]) if paths and paths.get("plot") else None,
        "info": {k: v for k, v in result.info.items() if k != "feasible_objectives"},
    }
