"""Plots of transmission-error results. Drawing only: every number comes from :mod:`swingdrive.te`."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np


def _masked(res):
    y = np.where(res.valid, res.te_deg, np.nan)  # gaps at masked (dwell) points, never drawn as numbers
    return np.degrees(res.ring_angle), y


def plot_te(result, ax=None, label=None, unit: str = "deg"):
    """TE [deg or arcsec] against the nominal ring angle [deg]; masked points are left as gaps."""
    if ax is None:
        _, ax = plt.subplots(figsize=(8, 3.5))
    x, y = _masked(result)
    if unit == "arcsec":
        y = y * 3600.0
    ax.plot(x, y, lw=1.0, label=label or f"{result.model}, {result.combine}")
    ax.set_xlabel("ring angle [deg]")
    ax.set_ylabel(f"TE [{'arcsec' if unit == 'arcsec' else 'deg'}]")
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.grid(True, lw=0.3)
    return ax


def plot_paper_study(study, path_prefix):
    """Wei 2020, Fig. 6a-g recomputed: one PNG per error type (all models overlaid) and a 7-panel overview.

    Returns the list of files written.
    """
    # the study's own labels, in its order; the loaded row has its own panel below (no per-model curves)
    labels = {row["error"]: row["label"] for row in study.rows if (row["error"], study.models[0]) in study.curves}
    groups = list(labels)
    files = []
    for k, g in enumerate(groups):
        fig, ax = plt.subplots(figsize=(8, 3.5))
        for m in study.models:
            plot_te(study.curves[(g, m)], ax, label=m)
        ax.set_title(f"Fig. 6{'abcdefg'[k]}: {labels[g]}, tooth 0, {study.combine}")
        ax.legend(loc="upper right", fontsize=8)
        fig.tight_layout()
        name = f"{path_prefix}fig6{'abcdefg'[k]}_{g}.png"
        fig.savefig(name, dpi=120)
        plt.close(fig)
        files.append(name)
    fig, axes = plt.subplots(len(groups), 1, figsize=(9, 2.2 * len(groups)), sharex=True)
    for ax, g in zip(axes, groups):
        for m in study.models:
            plot_te(study.curves[(g, m)], ax, label=m)
        ax.set_title(labels[g], fontsize=9)
        ax.set_xlabel("")
    axes[0].legend(loc="upper right", fontsize=7, ncol=len(study.models))
    axes[-1].set_xlabel("ring angle [deg]")
    fig.suptitle("Wei 2020, Fig. 6 recomputed: errors 0.006 mm, phases pi/3")
    fig.tight_layout()
    name = f"{path_prefix}fig6_overview.png"
    fig.savefig(name, dpi=110)
    plt.close(fig)
    files.append(name)
    if getattr(study, "loaded_curves", None):
        fig, ax = plt.subplots(figsize=(8, 3.5))
        for m, res in study.loaded_curves.items():
            plot_te(res, ax, label=m, unit="arcsec")
        ax.set_title(f"all six errors, assembled drive at {study.loaded_torque_Nm:g} N·m (elastic teeth, wind-up included)",
                     fontsize=9)
        ax.legend(loc="upper right", fontsize=8)
        fig.tight_layout()
        name = f"{path_prefix}loaded_{study.loaded_torque_Nm:g}Nm.png"
        fig.savefig(name, dpi=120)
        plt.close(fig)
        files.append(name)
    return files


def plot_verification(verification, path):
    """Log-log plot of max |linear - exact| against the error size, with the slope-2 reference."""
    fig, ax = plt.subplots(figsize=(6, 4.5))
    x = verification.sizes_mm
    for g, d in verification.linear_vs_exact.items():
        ok = np.isfinite(d) & (d > 0)
        ax.loglog(x[ok], np.degrees(d[ok]) * 3600, "o-", ms=3, label=f"{g} (slope {verification.slopes[g]:.2f})" if verification.slopes[g] else g)
    ref = np.degrees(1e-3 * (x / x[0]) ** 2) * 3600 * (x[0] / 1e-1) ** 0
    ax.loglog(x, ref * 1e-3, "k--", lw=0.8, label="slope 2")
    ax.set_xlabel("error size [mm]")
    ax.set_ylabel("max |linear - exact| [arcsec]")
    ax.set_title("first-order model converges to the exact solution")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
