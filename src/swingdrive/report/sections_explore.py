"""The report's "Design exploration" section: the Pareto front of a ``swingdrive optimize --out DIR`` folder.

The folder is read, not recomputed: ``front.csv`` (one row per design: its config file, the
design variables, the objectives with their units in the header, the constraint margins) and the
``design_NNN.toml`` files it names. The plot is the explore package's own
(:func:`swingdrive.plot.explore_plots.plot_pareto`), with the paper's drive evaluated under the
paper's requirement for the same objectives (the mark ``swingdrive optimize`` draws for the paper's
requirement).
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path
from types import SimpleNamespace

from swingdrive.exceptions import ConfigError
from swingdrive.report import figures as F
from swingdrive.report.blocks import Para, Section, Table, figure
from swingdrive.report.names import num

_HEAD = re.compile(r"^(\w+) \[(.*)\]$")


def read_front(folder, option: str = "--front") -> dict:
    """The designs of an optimize folder: ``{"objectives": [...], "units": {...}, "rows": [...]}``.

    Raises :class:`ConfigError` (one line naming ``option``) if the folder, its ``front.csv`` or a
    design file it names is missing, or the CSV is not one ``swingdrive optimize`` writes.
    """
    from swingdrive.explore.objectives import OBJECTIVES

    d = Path(folder)
    if not d.is_dir():
        raise ConfigError(f"{option}={str(folder)!r}: no such folder (give the --out folder of swingdrive optimize)")
    path = d / "front.csv"
    if not path.is_file():
        raise ConfigError(f"{option}={str(folder)!r}: no front.csv in the folder (written by swingdrive optimize --out)")
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            table = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ConfigError(f"{option}={str(folder)!r}: front.csv cannot be read ({exc})") from None
    if not table or not table[0] or table[0][0] != "config":
        raise ConfigError(f"{option}={str(folder)!r}: front.csv has no 'config' column; not a swingdrive optimize front")
    header = table[0]
    objectives, units, margins = [], {}, []
    for h in header[1:]:
        m = _HEAD.match(h)
        if m and m.group(1) in OBJECTIVES:
            objectives.append(m.group(1))
            units[m.group(1)] = m.group(2)
        elif h.startswith("margin_"):
            margins.append(h)
    variables = {}
    for v in ("ring_teeth", "waves", "distribution_radius", "roller_radius", "swing_coefficient"):
        col = next((h for h in header if h == v or h.startswith(v + " [")), None)
        if col is None:
            raise ConfigError(f"{option}={str(folder)!r}: front.csv has no {v} column; not a swingdrive optimize front")
        variables[v] = col
    if len(objectives) < 2:
        raise ConfigError(f"{option}={str(folder)!r}: front.csv names fewer than two objectives; not a front")
    rows = []
    for i, r in enumerate(table[1:], start=2):
        if not r:
            continue
        if len(r) != len(header):
            raise ConfigError(f"{option}={str(folder)!r}: front.csv line {i} has {len(r)} fields, the header {len(header)}")
        rec = dict(zip(header, r))
        if not (d / rec["config"]).is_file():
            raise ConfigError(f"{option}={str(folder)!r}: front.csv line {i} names {rec['config']!r}, which is not in the folder")
        try:
            rec["objectives"] = {o: float(rec[f"{o} [{units[o]}]"]) for o in objectives}
            rec["margins"] = {m[7:]: float(rec[m]) for m in margins}
            rec["variables"] = {v: float(rec[c]) for v, c in variables.items()}
        except ValueError:
            raise ConfigError(f"{option}={str(folder)!r}: front.csv line {i}: an objective or margin is not a number") from None
        rows.append(rec)
    if not rows:
        raise ConfigError(f"{option}={str(folder)!r}: front.csv lists no designs")
    return {"objectives": objectives, "units": units, "rows": rows, "folder": d, "plot": d / "pareto.png"}


def front_section(folder):
    """The section of a front folder (:func:`read_front`): the Pareto plot and the table of designs."""
    from swingdrive.explore.objectives import OBJECTIVES, evaluate
    from swingdrive.explore.requirement import paper_requirement
    from swingdrive.plot.explore_plots import plot_pareto

    front = read_front(folder)
    names = front["objectives"]
    req = paper_requirement()
    paper = evaluate(dict(req.reference), req, names)
    result = SimpleNamespace(objectives=tuple(names), info={}, evaluations=None,
                             designs=[SimpleNamespace(objectives=r["objectives"]) for r in front["rows"]], paper=paper)
    fig = plot_pareto(result)
    fig.axes[0].set_title(f"Pareto front: {len(front['rows'])} designs ({front['folder'].name}/front.csv)")
    fig = F.adopt(fig, 3.4)
    sec = Section("exploration", "Design exploration (Pareto front)")
    sec.blocks.append(Para(
        f"{len(front['rows'])} non-dominated designs of the front in {front['folder'].name}/ (swingdrive optimize); "
        f"objectives: " + ", ".join(f"{o} [{front['units'][o]}] ({OBJECTIVES[o].sense}imise)" for o in names)
        + ". Every design is a ready-to-use config file in that folder. A margin is the distance to its constraint "
          "(>= 0: met), in the constraint's unit."))
    sec.blocks.append(figure(fig, "Pareto front" + (f": {names[0]} against {names[1]}, colour {names[2]}"
                                                        if len(names) == 3 else "")
                                + ". Red star: the paper's drive (Wei 2020) evaluated under the paper's requirement."))
    margins = [m for m in front["rows"][0]["margins"] if m != "ratio"]  # the ratio is an equality (margin 0)
    heads = (["config", "Zk / Zh", "r_c [mm]", "r [mm]", "A [rad]"] + [f"{o} [{front['units'][o]}]" for o in names]
             + ["tightest margin"])
    rows = []
    for r in front["rows"]:
        tight = min(margins, key=lambda m: r["margins"][m]) if margins else None
        v = r["variables"]
        rows.append([r["config"], f"{int(v['ring_teeth'])} / {int(v['waves'])}", num(v["distribution_radius"]),
                     num(v["roller_radius"]), num(v["swing_coefficient"])]
                    + [num(r["objectives"][o]) for o in names]
                    + ([f"{tight.replace('_', ' ')} {num(r['margins'][tight])}"] if tight else ["-"]))
    sec.blocks.append(Table("Designs of the front", heads, rows))
    p = paper.objectives
    sec.blocks.append(Table("The paper's drive under the paper's requirement", ["objective", "value"],
                              [[f"{o} [{front['units'][o]}]", num(p[o]) if o in p and math.isfinite(p[o]) else "-"]
                               for o in names]))
    return sec
