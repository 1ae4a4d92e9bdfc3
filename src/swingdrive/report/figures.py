"""Figures of the report (matplotlib, Agg). Drawing only: every curve is a library result.

The drive picture and the profile figure come from :mod:`swingdrive.plot.drawing`, the tolerance
and Sobol figures from :mod:`swingdrive.plot.tolerance_plots`, the rig figures from
:mod:`swingdrive.rig.plot`. The TE figures are drawn here because a report needs what the quick
plots do not: TE in arc-seconds, round-off below the model's resolution drawn as 0, axes scaled to
the curves (a combined TE is not pulled toward 0), legends outside the curves and the paper's
stated values drawn on its figures.

Every figure leaves this module through :func:`finish`, which moves each legend outside its axes
(to the right), so that no legend covers a curve, in the HTML and in the PDF alike.
"""

from __future__ import annotations

import base64
import io

import matplotlib.pyplot as plt
import numpy as np

from swingdrive.constants import ARCSEC_PER_DEG
from swingdrive.report.names import GROUP_NAMES, MODEL_NAMES
from swingdrive.resolution import TE_RESOLUTION_ARCSEC, te_arcsec

FIGURE_DPI = 160  # PNG resolution, one rendering for the HTML and the PDF: 1120 px across the A4 text frame
WIDTH_IN = 7.0  # [in] figure width: the A4 text frame (174 mm) at 1:1, so 8 pt text prints at 8 pt
MODEL_STYLE = {"paper": dict(color="tab:orange", ls="--"), "linear": dict(color="tab:blue", ls="-"),
               "exact": dict(color="k", ls=":")}

SHORT_MODEL_NAMES = {"paper": "paper model (eqs 25-27)", "linear": "linear model", "exact": "exact model"}

plt.rcParams.update({"font.size": 8, "axes.titlesize": 9, "axes.labelsize": 8, "legend.fontsize": 7.5,
                     "xtick.labelsize": 7.5, "ytick.labelsize": 7.5})


def png_bytes(fig, dpi: int = FIGURE_DPI) -> bytes:
    """The figure rendered as PNG, cropped to its content.

    Parameters
    ----------
    fig : matplotlib Figure
    dpi : int
        Resolution [dots per inch]; the default :data:`FIGURE_DPI` is the report's one rendering.

    Returns
    -------
    bytes
        The PNG file's content.
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return buf.getvalue()


def png_data_uri(fig, dpi: int = FIGURE_DPI) -> str:
    """The figure as a ``data:image/png;base64,...`` URI (the report stays one self-contained file)."""
    return "data:image/png;base64," + base64.b64encode(png_bytes(fig, dpi)).decode("ascii")


def finish(fig, legend: str = "above"):
    """Move every legend outside its axes so that none covers a curve.

    ``legend="above"``: in rows above the axes (charts: every chart keeps the full width);
    ``"right"``: to the right, top aligned (drawings with an equal aspect ratio).
    """
    for ax in fig.axes:
        for text in ax.texts:  # a boxed key placed inside the axes (e.g. the rig's "expected orders") moves beside them
            if text.get_transform() == ax.transAxes and text.get_bbox_patch() is not None:
                text.set_position((1.01, 0.0 if legend == "right" else 1.0))
                text.set_ha("left")
                text.set_va("bottom" if legend == "right" else "top")
        leg = ax.get_legend()
        if leg is None:
            continue
        handles, labels = leg.legend_handles, [t.get_text() for t in leg.get_texts()]
        leg.remove()
        if legend == "right":
            ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                      fontsize=7.5, frameon=False)
        else:
            ax.set_title("")  # the legend takes the place above the axes; the caption carries the title
            ax.legend(handles, labels, loc="lower left", bbox_to_anchor=(0.0, 1.01), borderaxespad=0.0,
                      ncol=_columns(labels, ax), fontsize=7.5, frameon=False, columnspacing=1.2, handlelength=2.2)
    sup = getattr(fig, "_suptitle", None)  # a suptitle is said again by the caption, which does not overprint
    if sup is not None:
        sup.set_visible(False)
    fig.tight_layout()
    return fig


CHAR_IN = 0.058  # [in] mean width of a 7.5 pt DejaVu Sans character
HANDLE_IN = 0.55  # [in] legend handle, its padding and the column spacing


def _columns(labels, ax) -> int:
    """Most legend columns (up to 3) whose rows fit the axes' width, so the legend never widens the figure."""
    width = ax.get_position().width * ax.figure.get_size_inches()[0]
    for ncol in (3, 2):
        cols = [labels[k::ncol] for k in range(ncol)]
        need = sum(max(len(t) for t in col) * CHAR_IN + HANDLE_IN for col in cols if col)
        if need <= width:
            return min(ncol, len(labels))
    return 1


def _curve(res):
    """Ring angle [deg] and TE [arcsec] of a TE result, gaps where the model is not valid, round-off as 0."""
    y = np.where(res.valid, te_arcsec(np.asarray(res.te_deg) * ARCSEC_PER_DEG), np.nan)
    return np.degrees(res.ring_angle), y


def _scale_to(ax, ys, pad: float = 0.08):
    """Y limits from the curves' own range (with a margin), never forced to include 0."""
    vals = np.concatenate([np.asarray(y)[np.isfinite(y)] for y in ys]) if ys else np.array([])
    if vals.size == 0:
        return
    lo, hi = float(vals.min()), float(vals.max())
    span = hi - lo
    if span < 10 * TE_RESOLUTION_ARCSEC:  # a flat curve: a window of +-1 arcsec around it
        lo, hi, span = lo - 1.0, hi + 1.0, 2.0
    ax.set_ylim(lo - pad * span, hi + pad * span)


def drive_figure(design, wg_angle_rad: float = 0.0):
    """The assembled drive at one WG angle, sized for the report (:func:`swingdrive.plot.drawing.plot_drive`).

    Parameters
    ----------
    design : Design
    wg_angle_rad : float
        WG angle ``phi`` [rad].

    Returns
    -------
    matplotlib Figure
        :data:`WIDTH_IN` x 4.6 in, no title (the caption carries it), legend to the right.
    """
    from swingdrive.plot.drawing import plot_drive

    fig = plot_drive(design, wg_angle_rad)
    fig.set_size_inches(WIDTH_IN, 4.6)
    fig.axes[0].set_title("")
    return finish(fig, "right")


def profiles_figure(design):
    """Pitch curves and actual profiles of the WG and the ring, sized for the report.

    Drawn by :func:`swingdrive.plot.drawing.plot_profiles` in the body frames of the two parts.

    Parameters
    ----------
    design : Design

    Returns
    -------
    matplotlib Figure
        :data:`WIDTH_IN` x 4.6 in, no title (the caption carries it), legend to the right.
    """
    from swingdrive.plot.drawing import plot_profiles

    fig = plot_profiles(design)
    fig.set_size_inches(WIDTH_IN, 4.6)
    fig.axes[0].set_title("")
    return finish(fig, "right")


def te_groups_figure(results: dict):
    """One panel per error group (and all errors together): TE [arcsec] against the ring angle [deg]."""
    names = list(results)
    fig, axes = plt.subplots(len(names), 1, figsize=(WIDTH_IN, 1.25 * len(names) + 0.5), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        x, y = _curve(results[name])
        ax.plot(x, y, lw=0.9, color="k" if name == "combined" else "tab:blue")
        _scale_to(ax, [y])
        ax.set_title(GROUP_NAMES.get(name, name), fontsize=8, loc="left", pad=2)
        ax.set_ylabel("TE [arcsec]")
        ax.grid(True, lw=0.3)
    axes[-1, 0].set_xlabel("ring angle η [deg]")
    axes[-1, 0].set_xlim(0, 360)
    return finish(fig)


def _finish_ring_revolution(fig, ax, ylabel: str, y_from_zero: bool = False):
    """Axis range 0..360 deg (and y from 0 if asked), labels, grid and legend of a chart over one ring revolution."""
    ax.set_xlim(0, 360)
    if y_from_zero:
        ax.set_ylim(bottom=0)
    ax.set_xlabel("ring angle η [deg]")
    ax.set_ylabel(ylabel)
    ax.grid(True, lw=0.3)
    ax.legend()
    return finish(fig)


def te_models_figure(results: dict):
    """The combined TE of each model overlaid, TE [arcsec] against the ring angle [deg]."""
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 2.8))
    ys = []
    for model, res in results.items():
        x, y = _curve(res)
        ys.append(y)
        ax.plot(x, y, lw=1.0, label=MODEL_NAMES.get(model, model), **MODEL_STYLE.get(model, {}))
    _scale_to(ax, ys)
    return _finish_ring_revolution(fig, ax, "TE [arcsec]")


def paper_figure(curves: dict, group: str, models, stated: dict, ratio: float):
    """One panel of Wei 2020, Fig. 6a-g recomputed (one tooth over a ring revolution), the paper's stated values drawn.

    Parameters
    ----------
    curves : dict
        ``{(group, model): TEResult}`` of :func:`swingdrive.te.study.paper_study`.
    group : str
        The error group of the panel, a key of :data:`~swingdrive.te.study.GROUP_LABELS` (``"combined"``
        for Wei 2020, Fig. 6g).
    models : sequence of str
        The models drawn, each a curve of TE [arcsec] against the ring angle [deg].
    stated : dict
        ``{"max_arcsec": value}`` draws the paper's stated maximum |TE| [arcsec] as dash-dot lines at +-value;
        ``{"peaks": n}`` marks the local maxima of the exact (or last) model and states ``n``;
        ``{"half_wg_rev": True}`` draws the half WG revolutions (the paper's "two identical changes
        per WG revolution").
    ratio : float
        ``i`` [-]: a WG revolution is ``360 / i`` deg of ring angle.

    Returns
    -------
    matplotlib Figure
    """
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 2.6))
    ys = []
    for m in models:
        x, y = _curve(curves[(group, m)])
        ys.append(y)
        ax.plot(x, y, lw=0.9, label=SHORT_MODEL_NAMES.get(m, m), **MODEL_STYLE.get(m, {}))
    if "max_arcsec" in stated:
        v = stated["max_arcsec"]
        ax.axhline(v, color="tab:red", lw=1.0, ls="-.", label=f"Wei 2020: max |TE| = {v / 3600:g}° = {v:.1f}″")
        ax.axhline(-v, color="tab:red", lw=1.0, ls="-.")
        ys.append(np.array([v, -v]))
    if "peaks" in stated:
        x, y = _curve(curves[(group, models[-1])])
        yv = np.where(np.isfinite(y), y, -np.inf)
        left, right = np.roll(yv, 1), np.roll(yv, -1)
        peaks = np.isfinite(y) & (yv > left) & (yv >= right) & np.isfinite(np.roll(y, 1)) & np.isfinite(np.roll(y, -1))
        ax.plot(x[peaks], y[peaks], "v", color="tab:red", ms=4,
                label=f"{int(peaks.sum())} local maxima (Wei 2020: {stated['peaks']})")
    if stated.get("half_wg_rev"):
        step = 180.0 / ratio
        for k, xv in enumerate(np.arange(step, 360.0, step)):
            ax.axvline(xv, color="0.5", lw=0.6, ls=":", label="half WG revolutions (Wei 2020: 2 equal changes per WG rev.)" if k == 0 else None)
    _scale_to(ax, ys)
    return _finish_ring_revolution(fig, ax, "TE [arcsec]")


def histogram_figure(values_arcsec, xlabel: str, marks: dict | None = None):
    """Histogram of a Monte-Carlo output, with optional vertical marks ``{label: value}``."""
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 2.8))
    v = np.asarray(values_arcsec, dtype=float)
    v = v[np.isfinite(v)]
    ax.hist(v, bins=min(60, max(10, int(np.sqrt(v.size)))), color="#4c72b0", alpha=0.8)
    for k, (label, x) in enumerate((marks or {}).items()):
        ax.axvline(x, color=f"C{k + 1}", lw=1.2, label=f"{label} = {x:.4g}")
    if marks:
        ax.legend()
    ax.set_xlabel(xlabel)
    ax.set_ylabel("assemblies")
    ax.grid(True, lw=0.3)
    return finish(fig)


def adopt(fig, height_in: float | None = None):
    """A figure drawn elsewhere in the library, sized to the report's width, legends moved outside."""
    w, h = fig.get_size_inches()
    fig.set_size_inches(WIDTH_IN, height_in or h * WIDTH_IN / w)
    return finish(fig)


# --- the loaded drive (swingdrive.load) ------------------------------------------------------------

def torque_angle_figure(ds):
    """Torque against wind-up from -T_R to +T_R (Datasheet.curve), with the lost-motion band of +-3 % T_R."""
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 2.9))
    ax.plot(ds.curve_angle_arcmin, ds.curve_torque_Nm, color="k", lw=1.2, marker=".", ms=2.5, label="torque-angle curve")
    band = 0.03 * ds.rated_torque_Nm
    ax.axhspan(-band, band, color="tab:orange", alpha=0.25, lw=0, label=f"±3 % of T_R (lost motion {ds.lost_motion_arcmin:.4g} arcmin)")
    ax.set_xlabel("wind-up of the output [arcmin]")
    ax.set_ylabel("transmitted torque T [N·m]")
    ax.grid(True, lw=0.3)
    ax.legend()
    return finish(fig)


def _ring_revolution_axes(ds, design, height_in: float):
    """A chart over one ring revolution of a datasheet's working-torque curves: figure, axes and the
    ring angles η [deg] of its WG positions."""
    fig, ax = plt.subplots(figsize=(WIDTH_IN, height_in))
    return fig, ax, np.degrees(ds.te_wg_angle) / design.ratio


def load_sharing_figure(ds, design):
    """Ring contact force of each tooth over a ring revolution at the working torque."""
    fig, ax, eta = _ring_revolution_axes(ds, design, 2.9)
    f = np.where(ds.force_ring_N > 0, ds.force_ring_N, np.nan)
    cmap = plt.get_cmap("tab10" if f.shape[1] <= 10 else "tab20")
    for j in range(f.shape[1]):
        ax.plot(eta, f[:, j], lw=0.9, color=cmap(j % cmap.N), label=f"tooth {j}")
    return _finish_ring_revolution(fig, ax, "ring contact force P_K [N]")


def pressure_figure(ds, design):
    """Largest Hertz pressure over the teeth, at the ring and at the WG, over a ring revolution, against the allowable."""
    fig, ax, eta = _ring_revolution_axes(ds, design, 2.7)
    ax.plot(eta, ds.pressure_ring_MPa.max(axis=1), color="tab:red", lw=1.0, label="ring contact, largest over the teeth")
    ax.plot(eta, ds.pressure_wg_MPa.max(axis=1), color="tab:blue", lw=1.0, label="wave-generator contact")
    ax.axhline(ds.allowable_pressure_MPa, color="k", ls="--", lw=1.0, label=f"allowable {ds.allowable_pressure_MPa:g} MPa")
    return _finish_ring_revolution(fig, ax, "max. Hertz pressure p0 [MPa]", y_from_zero=True)
