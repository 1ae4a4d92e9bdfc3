"""Figures of the design exploration: the Pareto front and parameter sweeps (drawing only, no computation)."""

from __future__ import annotations

import numpy as np


def _label(name):
    from swingdrive.explore.objectives import OBJECTIVES

    o = OBJECTIVES.get(name)
    if o is None:
        return name
    better = "lower" if o.sense == "min" else "higher"
    return f"{name.replace('_', ' ')} [{o.unit}] ({better} is better)"


def plot_pareto(result, path=None, ax=None):
    """Front of an :class:`~swingdrive.explore.search.OptimizeResult`, the paper's drive marked.

    Two objectives: one against the other. Three: the first two as axes and the third as colour.
    Grey dots are the other feasible designs evaluated during the search.
    """
    import matplotlib.pyplot as plt

    names = result.objectives
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(7.5, 5.5), dpi=120)
    else:
        fig = ax.figure
    F = np.array([[ev.objectives[n] for n in names] for ev in result.designs])
    cloud = np.asarray(result.info.get("feasible_objectives", []), float)
    if cloud.size:
        ax.scatter(cloud[:, 0], cloud[:, 1] if len(names) > 1 else np.zeros(len(cloud)), s=8, c="0.8",
                   label="feasible designs evaluated", zorder=1)
    y = F[:, 1] if len(names) > 1 else np.zeros(len(F))
    if len(names) == 3:
        sc = ax.scatter(F[:, 0], y, c=F[:, 2], cmap="viridis", s=36, edgecolors="k", linewidths=0.4,
                        label="Pareto front", zorder=3)
        fig.colorbar(sc, ax=ax, label=_label(names[2]))
    else:
        order = np.argsort(F[:, 0])
        ax.plot(F[order, 0], y[order], "o-", color="C0", ms=5, label="Pareto front", zorder=3)
    paper = result.paper
    if paper.objectives:
        py = paper.objectives[names[1]] if len(names) > 1 else 0.0
        ax.scatter([paper.objectives[names[0]]], [py], marker="*", s=260, c="red", edgecolors="k", zorder=5,
                   label="paper's drive (Wei 2020)" + ("" if paper.feasible else ", infeasible here"))
    from swingdrive.explore.objectives import OBJECTIVES

    limits = result.info.get("limits", {})
    tag = lambda n: f"required {n.replace('_', ' ')} {limits[n]:g} {OBJECTIVES[n].unit}"  # noqa: E731
    if names[0] in limits:
        ax.axvline(limits[names[0]], color="0.3", ls="--", lw=1, label=tag(names[0]))
    if len(names) > 1 and names[1] in limits:
        ax.axhline(limits[names[1]], color="0.3", ls=":", lw=1, label=tag(names[1]))
    ax.set_xlabel(_label(names[0]))
    if len(names) > 1:
        ax.set_ylabel(_label(names[1]))
    ax.set_title(f"Pareto front: {len(result.designs)} designs from {result.evaluations} evaluated")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    if path is not None:
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)
    return fig


def plot_sweep(result, path=None):
    """A sweep (:class:`~swingdrive.explore.sweep.SweepResult`): one line per metric for one parameter;
    for two parameters one heat map per metric with the boundary of the valid region drawn."""
    import matplotlib.pyplot as plt

    metrics = list(result.metrics)
    n = len(metrics)
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 4.2), dpi=120, squeeze=False)
    p = result.params
    valid = np.asarray(result.valid, bool)
    for ax, m in zip(axes[0], metrics):
        z = np.asarray(result.metrics[m], float)
        if len(p) == 1:
            x = p[0][1]
            ax.plot(x, np.where(valid, z, np.nan), "o-", ms=3, label="valid")
            if (~valid).any():
                ax.plot(x[~valid], np.where(np.isfinite(z[~valid]), z[~valid], np.nan), "x", color="C3",
                        label="invalid or undercut")
                for xi in x[~valid]:
                    ax.axvspan(xi - 0.5 * _step(x), xi + 0.5 * _step(x), color="C3", alpha=0.08, lw=0)
            ax.set_xlabel(f"{p[0][0]} [{result.units[p[0][0]]}]")
            ax.set_ylabel(_label(m))
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
        else:
            (nx, x), (ny, y) = p
            zz = np.where(valid, z, np.nan)
            mesh = ax.pcolormesh(x, y, zz.T, shading="nearest", cmap="viridis")
            fig.colorbar(mesh, ax=ax, label=_label(m))
            if valid.any() and (~valid).any():
                ax.contour(x, y, valid.T.astype(float), levels=[0.5], colors="red", linewidths=1.5)
            ax.plot([], [], color="red", label="validity boundary")
            ax.set_xlabel(f"{nx} [{result.units[nx]}]")
            ax.set_ylabel(f"{ny} [{result.units[ny]}]")
            ax.legend(fontsize=8, loc="upper right")
        if result.base is not None and len(p) == 2:
            ax.plot([result.base[p[0][0]]], [result.base[p[1][0]]], "w*", ms=12, mec="k")
    fig.suptitle("sweep of " + " x ".join(name for name, _ in p) + " (blank / red: invalid design or undercut)",
                 fontsize=10)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path)
        plt.close(fig)
    return fig


def _step(x):
    return float(np.diff(x).mean()) if len(x) > 1 else 1.0
