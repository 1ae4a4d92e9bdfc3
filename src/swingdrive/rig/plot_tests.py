"""Figures of the datasheet tests: the hysteresis loop with each figure marked where it was read, and the
bidirectional TE test (forward and backward runs over one output revolution).

Computation never draws (STYLE.md): these take :class:`~swingdrive.rig.hysteresis.HysteresisResult` and
:class:`~swingdrive.rig.bidirectional.BidirectionalResult`. Angles of the loop in arc-minutes (the unit of
lost motion on datasheets), TE in arc-seconds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swingdrive.rig.plot import pyplot


def _mid(r, tau):
    lv = np.array(sorted(r.levels))
    k = float(lv[int(np.argmin(np.abs(lv - tau)))])
    return k, r.levels[k]


def _loop(ax, r):
    T, a, c = r.loop_torque_Nm, r.loop_angle_arcmin, r.loop_cycle
    used = c > 0
    ax.plot(T[~used], a[~used], ".", ms=0.6, color="0.75", rasterized=True)
    ax.plot(T[used], a[used], ".", ms=0.6, color="tab:blue", alpha=0.5, rasterized=True)
    ax.plot([], [], "o", ms=3, color="0.75", label="samples not used (virgin curve, partial ramps)")
    ax.plot([], [], "o", ms=3, color="tab:blue", alpha=0.5, label=f"samples of the {r.cycles_used} cycle(s) used")
    lv = sorted(r.levels)
    ax.plot(lv, [r.levels[t][2] for t in lv], "-", color="k", lw=0.8, label="mid-line (read points)")


def plot_hysteresis(r, path=None):
    """The torque–angle loop: whole loop (rigidity, K1–K3) and a zoom at zero torque (lost motion,
    hysteresis loss). Saved to ``path`` if given.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(13, 5.8), constrained_layout=True)
    T_R = r.rated_torque_Nm
    for ax in (a1, a2):
        _loop(ax, r)
        ax.axhline(0, color="0.6", lw=0.5)
        ax.axvline(0, color="0.6", lw=0.5)
        ax.set_xlabel("torque [N m]")
        ax.set_ylabel("angle from the loop centre [arcmin]")
        ax.grid(alpha=0.3)
    # rigidity secant on both halves
    lo, hi = r.rigidity_range_Nm
    for s in (1, -1):
        t1, (_, _, m1) = _mid(r, s * lo)
        t2, (_, _, m2) = _mid(r, max(r.levels) if s > 0 else min(r.levels))
        ax = a1
        ax.plot([t1, t2], [m1, m2], "-", color="tab:red", lw=2.2,
                label=f"rigidity {r.rigidity_Nm_per_arcmin:.4g} N m/arcmin (secant {lo:.4g}..{hi:.4g} N m)" if s > 0 else None)
        ax.plot([t1, t2], [m1, m2], "o", color="tab:red", ms=5)
    if r.k_Nm_per_arcmin:
        bounds = [0.0, r.thresholds_Nm[0], r.thresholds_Nm[1], min(T_R, hi)]
        colors = ("tab:green", "tab:purple", "tab:brown")
        for j, (b0, b1) in enumerate(zip(bounds[:-1], bounds[1:])):
            for s in (1, -1):
                t0, (_, _, m0) = _mid(r, s * b0)
                t1, (_, _, m1) = _mid(r, s * b1)
                a1.plot([t0, t1], [m0, m1], "--", color=colors[j], lw=1.6,
                        label=f"K{j + 1} = {r.k_Nm_per_arcmin[j]:.4g} N m/arcmin ({b0:g}..{b1:g} N m)" if s > 0 else None)
    a1.set_title(f"hysteresis loop, rated torque {T_R:g} N m")
    a1.legend(loc="upper left", fontsize=8)
    # zoom: lost motion and hysteresis loss
    z = 0.1 * T_R
    t_p, (_, _, m_p) = _mid(r, 0.03 * T_R)
    t_n, (_, _, m_n) = _mid(r, -0.03 * T_R)
    _, (u0, d0, _) = _mid(r, 0.0)
    a2.plot([t_p, t_n], [m_p, m_n], "s", color="tab:red", ms=6, label=f"mid-points at +-3 % T_R: lost motion {r.lost_motion_arcmin:.4g}'")
    a2.annotate("", xy=(t_p, m_p), xytext=(t_p, m_n), arrowprops={"arrowstyle": "<->", "color": "tab:red", "lw": 1.4})
    a2.plot([t_n, t_p], [m_n, m_n], ":", color="tab:red", lw=1.0)
    a2.plot([0, 0], [u0, d0], "D", color="tab:orange", ms=6, label=f"branches at 0 N m: hysteresis loss {r.hysteresis_loss_arcmin:.4g}'")
    a2.annotate("", xy=(-0.012 * T_R, d0), xytext=(-0.012 * T_R, u0), arrowprops={"arrowstyle": "<->", "color": "tab:orange", "lw": 1.4})
    m = (np.abs(r.loop_torque_Nm) <= z)
    if m.any():
        ys = r.loop_angle_arcmin[m]
        pad = 0.15 * (ys.max() - ys.min() + 1e-9)
        a2.set_ylim(ys.min() - pad, ys.max() + pad)
    a2.set_xlim(-z, z)
    a2.set_title("zoom at zero torque (+-10 % T_R)")
    a2.legend(loc="upper left", fontsize=8)
    fig.suptitle(f"hysteresis test: {Path(r.source).name}", fontsize=11)
    if path is not None:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig


def plot_bidirectional(r, path=None):
    """TE of the forward and backward runs over one output revolution, and their difference.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 7.5), sharex=True, constrained_layout=True,
                                 gridspec_kw={"height_ratios": [2, 1]})
    x = r.angle_deg
    for k, e in enumerate(r.forward_arcsec):
        a1.plot(x, e, color="tab:blue", lw=0.9, alpha=0.8, label="forward runs" if k == 0 else None)
    for k, e in enumerate(r.backward_arcsec):
        a1.plot(x, e, color="tab:orange", lw=0.9, alpha=0.8, label="backward runs" if k == 0 else None)
    for e, start, col in ((r.forward_arcsec.mean(axis=0), 0, "tab:blue"), (r.backward_arcsec.mean(axis=0), -1, "tab:orange")):
        i_max, i_min = int(np.argmax(e)), int(np.argmin(e))
        a1.plot([x[i_max]], [e[i_max]], "^", color=col, mec="k", ms=9, zorder=5)
        a1.plot([x[i_min]], [e[i_min]], "v", color=col, mec="k", ms=9, zorder=5)
        a1.plot([x[start]], [e[start]], "o", color=col, mec="k", ms=7, zorder=5)
    a1.plot([], [], "^", color="w", mec="k", label="largest + / - deviation of the mean (from the start, o)")
    a1.set_ylabel("output deviation [arcsec]")
    a1.set_title(f"transmission accuracy {r.transmission_accuracy_arcsec:.4g}\" (forward {r.accuracy_forward_arcsec:.4g}\", "
                 f"backward {r.accuracy_backward_arcsec:.4g}\")")
    a1.legend(loc="upper right", fontsize=8)
    a1.grid(alpha=0.3)
    d = r.difference_arcsec
    a2.plot(x, d, color="tab:red", lw=1.0)
    a2.axhline(r.lost_motion_in_motion_arcsec, color="tab:red", ls="--", lw=0.8,
               label=f"mean {r.lost_motion_in_motion_arcsec:.4g}\" (lost motion in motion)")
    a2.set_xlabel("output angle over the revolution [deg]")
    a2.set_ylabel("backward - forward [arcsec]")
    a2.legend(loc="upper right", fontsize=8)
    a2.grid(alpha=0.3)
    a2.set_xlim(x[0], x[-1])
    fig.suptitle(f"bidirectional TE test: {Path(r.source).name}", fontsize=11)
    if path is not None:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig
