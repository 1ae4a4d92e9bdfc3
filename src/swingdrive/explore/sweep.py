"""One- and two-parameter sweeps of a design: how the objectives move as one or two dimensions change.

A sweep starts from a config's design and varies the named parameters over a grid (``LO:HI:N``,
``N`` points including both ends; tooth counts are rounded to integers), keeping every other
dimension. At each point the drive is built with ``Design(...)``; a point is *valid* if that
succeeds and neither profile is undercut. Metrics are the objectives of
:mod:`swingdrive.explore.objectives`, computed at every point that is a valid ``Design`` (also
where a profile is undercut, so that the plot shows the trend up to the boundary); they are ``nan``
where the design cannot be built, with the reason kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from swingdrive.design import Design
from swingdrive.exceptions import ConfigError
from swingdrive.explore.requirement import VARIABLE_UNITS

SWEEP_PARAMETERS = ("ring_teeth", "waves", "distribution_radius", "rod_length", "base_radius", "roller_radius",
                    "swing_coefficient", "face_width")
MAX_POINTS = 10_000  # grid points at most (a 100 x 100 map); each is a full design evaluation


def parse_param(text: str, option: str = "--param") -> tuple:
    """``NAME=LO:HI:N`` -> ``(name, values)``; values ``linspace(LO, HI, N)``, integers for tooth counts."""
    if "=" not in text:
        raise ConfigError(f"{option}={text!r}: must be NAME=LO:HI:N, e.g. swing_coefficient=0.1:0.3:21")
    name, spec = (s.strip() for s in text.split("=", 1))
    if name not in SWEEP_PARAMETERS:
        raise ConfigError(f"{option}={text!r}: unknown parameter {name!r}; choose from {', '.join(SWEEP_PARAMETERS)}")
    parts = spec.split(":")
    if len(parts) != 3:
        raise ConfigError(f"{option}={text!r}: must be NAME=LO:HI:N")
    try:
        lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise ConfigError(f"{option}={text!r}: LO and HI must be numbers and N an integer") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        raise ConfigError(f"{option}={text!r}: LO < HI, both finite [{VARIABLE_UNITS[name]}]")
    if not 2 <= n <= 1000:
        raise ConfigError(f"{option}={text!r}: N must be from 2 to 1000 points")
    values = np.linspace(lo, hi, n)
    if name in ("ring_teeth", "waves"):
        values = np.unique(np.round(values)).astype(int)
        if len(values) < 2:
            raise ConfigError(f"{option}={text!r}: fewer than two distinct tooth counts in the range")
    return name, values


@dataclass
class SweepResult:
    """A sweep: ``params`` = [(name, values), ...] (1 or 2), ``metrics`` name -> array of the grid shape,
    ``valid`` bool array, ``reasons`` (str or None per point), ``base`` the starting design's values."""

    params: list
    metrics: dict
    valid: np.ndarray
    reasons: list
    units: dict
    base: dict | None = None
    info: dict = field(default_factory=dict)

    def plot(self, path=None):
        """One line plot per metric (one parameter) or heat map with the validity boundary (two); returns the
        Figure, written to ``path`` if given (:func:`swingdrive.plot.explore_plots.plot_sweep`)."""
        from swingdrive.plot.explore_plots import plot_sweep

        return plot_sweep(self, path)

    def to_dict(self) -> dict:
        """Plain values for ``--json``: swept parameters and metrics with their units, ``valid``, ``reasons``, ``base``."""
        from swingdrive.explore.objectives import OBJECTIVES

        return {
            "params": [{"name": n, "unit": self.units[n], "values": v.tolist()} for n, v in self.params],
            "metrics": {m: {"unit": OBJECTIVES[m].unit, "sense": OBJECTIVES[m].sense, "values": a.tolist()}
                        for m, a in self.metrics.items()},
            "valid": self.valid.tolist(),
            "reasons": self.reasons,
            "base": self.base,
        }


def sweep(base_params: dict, params, metrics, requirement, *, progress: bool = False) -> SweepResult:
    """Evaluate ``metrics`` over the grid of ``params`` around ``base_params``.

    Parameters
    ----------
    base_params : dict
        ``Design`` keys plus ``face_width`` [mm].
    params : list of (name, values)
        One or two parameters (:func:`parse_param`).
    metrics : sequence of str
        Objective names.
    requirement : Requirement
        Supplies ``ring_wall``, the tolerances and Monte Carlo settings, the load figures.
    """
    import sys

    from tqdm import tqdm

    from swingdrive.explore.objectives import evaluate

    if not 1 <= len(params) <= 2:
        raise ConfigError(f"params: give one or two parameters, got {len(params)}")
    if len(params) == 2 and params[0][0] == params[1][0]:
        raise ConfigError(f"params: {params[0][0]!r} given twice")
    shape = tuple(len(v) for _, v in params)
    if int(np.prod(shape)) > MAX_POINTS:
        raise ConfigError(f"params: {int(np.prod(shape))} grid points, at most {MAX_POINTS}")
    out = {m: np.full(shape, np.nan) for m in metrics}
    valid = np.zeros(shape, bool)
    reasons = np.empty(shape, dtype=object)
    with tqdm(total=int(np.prod(shape)), disable=not progress, file=sys.stderr, unit="pt", desc="sweep",
              leave=False) as bar:
        for idx in np.ndindex(*shape):
            p = dict(base_params)
            for (name, values), i in zip(params, idx):
                p[name] = int(values[i]) if name in ("ring_teeth", "waves") else float(values[i])
            try:
                Design(**{k: v for k, v in p.items() if k in Design.keys()})
            except ConfigError as exc:  # pragma: no cover - Design raises DesignError
                reasons[idx] = str(exc)
                bar.update(1)
                continue
            except ValueError as exc:
                reasons[idx] = str(exc)
                bar.update(1)
                continue
            ev = evaluate(p, requirement, metrics)
            for m in metrics:  # an undercut profile has no loaded-drive figures: nan there
                out[m][idx] = ev.objectives.get(m, np.nan)
            undercut = ev.margins["undercut"] + requirement.min_undercut_margin
            valid[idx] = undercut >= 0.0
            reasons[idx] = None if valid[idx] else f"undercut (margin {undercut:.3f} mm)"
            bar.update(1)
    base = {n: base_params[n] for n, _ in params}
    return SweepResult(list(params), out, valid, reasons.tolist(), {n: VARIABLE_UNITS[n] for n, _ in params}, base)
