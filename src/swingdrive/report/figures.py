"""Figures of the report (matplotlib; the caller picks the backend). Drawing only: every curve is a library result.

The drive picture and the profile figure come from :mod:`swingdrive.plot.drawing`; the TE curves
from :func:`swingdrive.plot.te_plots.plot_te`. The rig figures are :mod:`swingdrive.rig.plot`'s, the
tolerance histogram and the Sobol bars :mod:`swingdrive.plot.tolerance_plots`'s.
"""

from __future__ import annotations

import base64
import io

import matplotlib.pyplot as plt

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
