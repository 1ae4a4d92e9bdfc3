"""Plots of the loaded drive. Drawing only: every number comes from :mod:`swingdrive.load`."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np


def plot_torque_angle(curve, ax=None, label=None, rated_torque=None):
    """Torque--angle curve: torque [N·m] against the ring's wind-up [arcmin] (a torsion-rig hysteresis plot).

    ``curve`` is a :class:`swingdrive.load.TorqueAngleCurve` (or a :class:`~swingdrive.load.Datasheet`'s
    ``curve``); ``rated_torque`` [N·m] marks the lost-motion band (±3 %) and the rigidity secant (50-100 %).
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.plot(curve.angle_arcmin, curve.torque_Nm, lw=1.4, marker=".", ms=3, label=label or "torque-angle curve")
    if rated_torque:
        for f, style in ((0.03, ":"), (0.5, "--"), (1.0, "--")):
            for sign in (1, -1):
                ax.axhline(sign * f * rated_torque, color="0.6", lw=0.6, ls=style)
    ax.axhline(0.0, color="0.4", lw=0.6)
    ax.axvline(0.0, color="0.4", lw=0.6)
    ax.set_xlabel("output wind-up [arcmin] (input locked)")
    ax.set_ylabel("torque [N·m]")
    ax.grid(True, lw=0.3)
    return ax


def _wg_angle_axes(ds, ax):
    """The axes (a new 8 x 3.5 in figure if None) and the WG angles [deg] of a datasheet's load-point curves."""
    if ax is None:
        _, ax = plt.subplots(figsize=(8, 3.5))
    return ax, np.degrees(ds.te_wg_angle)


def _label_wg_axes(ax, ds, ylabel: str, what: str, legend: bool = False):
    """WG-angle x label, ``ylabel``, the title "``what`` at <load torque> N·m", (a small legend) and the grid."""
    ax.set_xlabel("WG angle [deg]")
    ax.set_ylabel(ylabel)
    ax.set_title(f"{what} at {ds.load_torque_Nm:g} N·m")
    if legend:
        ax.legend(fontsize=8)
    ax.grid(True, lw=0.3)
    return ax


def plot_load_sharing(ds, ax=None):
    """Ring contact force of every tooth [N] over the WG angle [deg] at the datasheet's load torque."""
    ax, x = _wg_angle_axes(ds, ax)
    for j in range(ds.force_ring_N.shape[1]):
        ax.plot(x, ds.force_ring_N[:, j], lw=0.8, label=f"tooth {j}")
    return _label_wg_axes(ax, ds, "ring contact force [N]", "load sharing")


def plot_contact_pressure(ds, ax=None):
    """Maximum Hertz pressure over the teeth [MPa] at the WG and the ring, against the allowable."""
    ax, x = _wg_angle_axes(ds, ax)
    ax.plot(x, ds.pressure_wg_MPa.max(1), lw=1.0, label="WG contact")
    ax.plot(x, ds.pressure_ring_MPa.max(1), lw=1.0, label="ring contact")
    ax.axhline(ds.allowable_pressure_MPa, color="r", lw=0.8, ls="--", label="allowable")
    return _label_wg_axes(ax, ds, "max p0 [MPa]", "Hertz pressure", legend=True)
