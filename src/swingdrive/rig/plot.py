"""Figures of rig measurements: the TE against time, the synchronous average, the order spectrum,
the measured-against-model overlay and the identified errors.

Computation never draws (STYLE.md): these functions take the result objects of
:mod:`swingdrive.rig.analysis` and :mod:`swingdrive.rig.compare` / :mod:`swingdrive.rig.identify`
and draw them on Matplotlib axes, with the caller's backend (the CLI picks Agg, a notebook keeps
its inline one). TE is shown in arc-seconds, the unit in which encoder accuracies are rated,
angles in degrees.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swingdrive.constants import ARCSEC_PER_DEG


def pyplot():
    """``matplotlib.pyplot``, imported on first drawing (the rig package itself does not need Matplotlib)."""
    import matplotlib.pyplot as plt  # imported when drawing: the rig package itself does not need matplotlib

    return plt


def plot_te_trace(result, ax):
    """TE against time for the first second of the recording (cf. Wei 2020, Fig. 10)."""
    ax.plot(result.trace_time_s, result.trace_te_deg * ARCSEC_PER_DEG, lw=0.6, color="tab:blue")
    out_rev_s = result.output_speed_rpm / 60.0
    if np.isfinite(out_rev_s) and out_rev_s > 0 and result.trace_time_s.size:
        for k in range(1, int(result.trace_time_s[-1] * out_rev_s) + 1):
            ax.axvline(k / out_rev_s, color="0.75", lw=0.6, zorder=0)
    ax.set_xlabel("time [s]  (grey: whole output revolutions)")
    ax.set_ylabel("TE [arcsec]")
    ax.set_title(f"measured TE, first {result.trace_time_s[-1] if result.trace_time_s.size else 0:.2g} s "
                 f"at {result.speed_rpm:.0f} r/min input")
    ax.grid(alpha=0.3)


def plot_sync_average(result, ax):
    """TE against ring angle: single revolutions (thin) and their synchronous average (bold)."""
    x = result.angle_deg
    revs = result.rev_te_deg
    per = result.period_revs
    for k in range(revs.shape[0]):
        ax.plot(x, revs[k] * ARCSEC_PER_DEG, lw=0.4, color="0.7", label="single revolutions" if k == 0 else None)
    ax.plot(x, result.sync_te_deg * ARCSEC_PER_DEG, lw=1.4, color="tab:red",
            label=f"synchronous average of {result.revolutions // per} period(s)")
    ax.set_xlim(0, 360.0 * per)
    ax.set_xticks(np.arange(0, 360.0 * per + 1, 45.0 if per == 1 else 90.0))
    ax.set_xlabel("ring angle [deg]")
    ax.set_ylabel("TE [arcsec]")
    ax.set_title(f"TE per output revolution: p-p {result.te_peak_to_peak_deg * ARCSEC_PER_DEG:.1f}\", "
                 f"RMS {result.te_rms_deg * ARCSEC_PER_DEG:.1f}\"")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)


def plot_order_spectrum(result, ax, max_order=None):
    """Amplitude of each order of the synchronous average, expected orders labelled."""
    orders = result.orders_all[1:]
    amp = result.amplitude_deg[1:] * ARCSEC_PER_DEG
    if max_order is None:
        labelled = [o.order for o in result.orders if o.label]
        max_order = 1.25 * max(labelled + [20.0])
    keep = orders <= max_order
    ax.vlines(orders[keep], 0, amp[keep], color="tab:blue", lw=1.0)
    floor = result.noise_floor_deg * ARCSEC_PER_DEG
    ax.axhline(floor, color="0.6", lw=0.8, ls="--", label=f"noise floor {floor:.2g}\"")
    top = amp[keep].max() if keep.any() else 1.0
    key = []
    for o in result.orders:
        if o.label and o.order <= max_order:
            a = o.amplitude_deg * ARCSEC_PER_DEG
            ax.plot([o.order], [a], "o", ms=4, color="tab:red")
            ax.annotate(f"{o.order:g}", (o.order, a), xytext=(0, 5), textcoords="offset points",
                        fontsize=8, ha="center", va="bottom", color="tab:red")
            key.append(f"{o.order:g}: {o.label}")
    if key:
        ax.text(0.99, 0.80, "expected orders\n" + "\n".join(key), transform=ax.transAxes, ha="right", va="top",
                fontsize=7, color="tab:red", bbox={"facecolor": "white", "edgecolor": "0.8", "alpha": 0.9})
    ax.set_ylim(0, top * 1.25)
    ax.set_xlim(0, max_order)
    ax.set_xlabel("order [per output revolution]")
    ax.set_ylabel("amplitude [arcsec]")
    ax.set_title("order spectrum of the synchronous average")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)


def plot_analysis(result, path=None):
    """The three panels of a rig analysis in one figure; saved to ``path`` if given.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(9, 10.5), constrained_layout=True)
    plot_te_trace(result, axes[0])
    plot_sync_average(result, axes[1])
    plot_order_spectrum(result, axes[2])
    fig.suptitle(f"rig analysis: {Path(result.source).name}", fontsize=11)
    if path is not None:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig


def plot_comparison(comparison, path=None, output_accuracy_arcsec=10.0):
    """Measured and model TE over one output revolution, and their difference.

    The difference panel shades the output encoder's rated accuracy (Wei 2020, sect. 6: +-10"),
    which the synchronous average cannot remove: a difference inside it is not a model error.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    c = comparison
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 7), sharex=True, constrained_layout=True,
                                 gridspec_kw={"height_ratios": [2, 1]})
    a1.plot(c.angle_deg, c.measured_deg * ARCSEC_PER_DEG, color="tab:blue", lw=1.2, label="measured (synchronous average)")
    a1.plot(c.angle_deg, c.model_deg * ARCSEC_PER_DEG, color="tab:orange", lw=1.2, ls="--",
            label=f"model ({c.model}, {c.combine}), shifted {c.shift_deg:+.3g} deg")
    a1.set_ylabel("TE [arcsec]")
    a1.set_title(f"measured vs model: max |diff| {c.max_diff_deg:.4f} deg, RMS {c.rms_diff_deg:.4f} deg, "
                 f"correlation {c.correlation:.3f}")
    a1.legend(loc="upper right", fontsize=8)
    a1.grid(alpha=0.3)
    a2.plot(c.angle_deg, (c.measured_deg - c.model_deg) * ARCSEC_PER_DEG, color="tab:red", lw=1.0)
    a2.axhline(0, color="0.5", lw=0.6)
    if output_accuracy_arcsec:
        a2.axhspan(-output_accuracy_arcsec, output_accuracy_arcsec, color="tab:green", alpha=0.12,
                   label=f"output encoder accuracy +-{output_accuracy_arcsec:g}\"")
        a2.legend(loc="upper right", fontsize=8)
    a2.set_xlabel("ring angle [deg]")
    a2.set_ylabel("measured - model [arcsec]")
    a2.set_xlim(c.angle_deg[0], c.angle_deg[0] + 360.0 * c.period_revs)
    a2.grid(alpha=0.3)
    if path is not None:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig


def plot_identification(ident, path=None):
    """Estimated component errors with their 1-sigma uncertainty (and the truth, if known).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    rows = [k for k, n in enumerate(ident.names) if n != "te_offset"]  # the offset is not a component error
    names = [ident.names[k] for k in rows]
    est = np.asarray(ident.estimate)[rows] * 1e3
    sig = np.asarray(ident.sigma)[rows] * 1e3
    y = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(8, 0.28 * len(names) + 1.8), constrained_layout=True)
    ax.errorbar(est, y, xerr=sig, fmt="o", ms=3, color="tab:blue", ecolor="tab:blue", capsize=2, label="estimate +- 1 sigma")
    if getattr(ident, "truth", None) is not None:
        ax.plot(np.asarray(ident.truth)[rows] * 1e3, y, "x", color="tab:red", label="injected")
    for k in np.flatnonzero(~np.asarray(ident.identifiable)[rows]):
        ax.axhspan(k - 0.5, k + 0.5, color="0.9", zorder=0)
    ax.axvline(0, color="0.5", lw=0.6)
    ax.set_yticks(y, names, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("component error [um]  (grey rows: not separable by the data)")
    ax.set_title("component errors identified from the measured TE")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3, axis="x")
    if path is not None:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig
