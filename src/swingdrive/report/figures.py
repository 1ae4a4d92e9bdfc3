"""Figures of the report (matplotlib; the caller picks the backend). Drawing only: every curve is a library result.

The drive picture and the profile figure come from :mod:`swingdrive.plot.drawing`; the TE curves
from :func:`swingdrive.plot.te_plots.plot_te`. The rig figures are :mod:`swingdrive.rig.plot`'s; the
tolerance histogram and the Sobol bars are plain charts of the result's arrays.
"""

from __future__ import annotations

import base64
import io

import matplotlib.pyplot as plt
import numpy as np

from swingdrive.te.study import GROUP_LABELS

FIGURE_DPI = 100  # PNG resolution in the HTML: sharp on screen, ~100 kB per figure


def png_data_uri(fig, dpi: int = FIGURE_DPI) -> str:
    """The figure as a ``data:image/png;base64,...`` URI (the report stays one self-contained file)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _label(group: str) -> str:
    return GROUP_LABELS.get(group, group).split(" (")[0]


def drive_figure(design, wg_angle_rad: float = 0.0):
    from swingdrive.plot.drawing import plot_drive

    return plot_drive(design, wg_angle_rad)


def profiles_figure(design):
    from swingdrive.plot.drawing import plot_profiles

    return plot_profiles(design)


def te_groups_figure(results: dict, title: str):
    """One panel per error group (and the combined error), TE [arcsec] against the ring angle."""
    from swingdrive.plot.te_plots import plot_te

    names = list(results)
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 1.9 * len(names) + 0.6), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        plot_te(results[name], ax, label=_label(name), unit="arcsec")
        ax.set_title(_label(name), fontsize=9, loc="left")
        ax.set_xlabel("")
    axes[-1, 0].set_xlabel("ring angle [deg]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def te_models_figure(results: dict, title: str):
    """The combined TE of each model overlaid."""
    from swingdrive.plot.te_plots import plot_te

    fig, ax = plt.subplots(figsize=(9, 3.6))
    for model, res in results.items():
        plot_te(res, ax, label=model, unit="arcsec")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig


def histogram_figure(values_arcsec, title: str, xlabel: str, marks: dict | None = None):
    """Histogram of a Monte-Carlo output, with optional vertical marks ``{label: value}``."""
    fig, ax = plt.subplots(figsize=(8, 3.4))
    v = np.asarray(values_arcsec, dtype=float)
    v = v[np.isfinite(v)]
    ax.hist(v, bins=min(60, max(10, int(np.sqrt(v.size)))), color="#4c72b0", alpha=0.8)
    for k, (label, x) in enumerate((marks or {}).items()):
        ax.axvline(x, color=f"C{k + 1}", lw=1.2, label=f"{label} = {x:.3g}")
    if marks:
        ax.legend(fontsize=8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("assemblies")
    ax.set_title(title, fontsize=10)
    ax.grid(True, lw=0.3)
    fig.tight_layout()
    return fig


def bar_figure(names, first, total=None, title: str = "", ylabel: str = "index"):
    """Grouped bars: first-order and (optionally) total-order indices per input."""
    fig, ax = plt.subplots(figsize=(max(6, 0.7 * len(names) + 2), 3.6))
    x = np.arange(len(names))
    w = 0.4 if total is not None else 0.7
    ax.bar(x - (w / 2 if total is not None else 0), first, w, label="first order S1")
    if total is not None:
        ax.bar(x + w / 2, total, w, label="total ST")
        ax.legend(fontsize=8)
    ax.set_xticks(x)
    ax.set_xticklabels(names, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, axis="y", lw=0.3)
    fig.tight_layout()
    return fig


def text_page(title: str, lines: list[str]):
    """A PDF page of text (the summary tables of the report)."""
    fig = plt.figure(figsize=(8.27, 11.69))  # A4 portrait [in]
    fig.text(0.07, 0.96, title, fontsize=14, weight="bold", va="top")
    y = 0.92
    for line in lines:
        if y < 0.04:
            break
        fig.text(0.07, y, line, fontsize=8, family="monospace", va="top")
        y -= 0.016
    return fig
