"""Pictures of the drive: the assembled mechanism at a WG angle, and the profiles of both members.

:func:`plot_drive` answers "what does the drive look like at this instant?": the wave generator
turned by ``phi``, the ring turned by ``eta = s phi / i`` (MODEL.md sect. 2), every swing rod from
its pivot on the distribution circle to its pin, every roller touching both profiles, and the two
contact normals of each tooth (``n_H`` at ``M``, ``n_K`` at ``N``) as short arrows. Teeth in their
lift interval (the ones that drive the ring) are drawn in a stronger colour. All positions come
from :func:`swingdrive.kinematics.mesh_state` and :func:`swingdrive.geometry.actual_profile`, so
the picture shows exactly what the model computes.

:func:`plot_profiles` shows the pitch and actual profiles of both members in their body frames,
with the radius of curvature that decides undercut.

Both functions draw on a given or new matplotlib axes and return the figure; saving is separate
(:func:`save_figure`). Lengths in mm.
"""

from __future__ import annotations

import math

import numpy as np

from swingdrive.geometry import actual_profile, pitch_curve, profile_checks, rotate
from swingdrive.kinematics import mesh_state

PROFILE_SAMPLES_PER_CYCLE = 400  # points per lobe / tooth space: smooth at screen resolution
NORMAL_ARROW_FRACTION = 1.2  # arrow length as a multiple of the roller radius
COLOURS = {"wg": "#1f77b4", "ring": "#d62728", "rod": "#555555", "roller": "#2ca02c", "lift": "#ff7f0e"}


def _axes(ax, figsize=(11, 8)):
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=figsize)
    else:
        fig = ax.figure
    return fig, ax


def _whole_member(design, member, curve="actual"):
    cycles = design.waves if member == "wg" else design.ring_teeth
    u = np.linspace(0.0, 2.0 * np.pi * cycles, PROFILE_SAMPLES_PER_CYCLE * cycles + 1)
    if curve == "actual":
        return actual_profile(design, u, member)
    return pitch_curve(design, u, member)[0]


def plot_drive(design, wg_angle: float = 0.0, ax=None, *, normals: bool = True, title: str | None = None):
    """Draw the assembled drive at WG angle ``wg_angle`` [rad] in the fixed frame.

    Parameters
    ----------
    design : Design
    wg_angle : float
        WG angle ``phi`` [rad].
    ax : matplotlib Axes, optional
    normals : bool
        Draw the contact normals ``n_H`` (at ``M``) and ``n_K`` (at ``N``) as arrows.
    title : str, optional

    Returns
    -------
    matplotlib Figure
    """
    from matplotlib.patches import Circle

    fig, ax = _axes(ax)
    phi = float(wg_angle)
    eta = phi / design.signed_ratio
    state = mesh_state(design, [phi])
    r = design.roller_radius
    rc = design.distribution_radius

    wg = rotate(_whole_member(design, "wg"), phi)
    ring = rotate(_whole_member(design, "ring"), eta)
    ring_out = 1.08 * np.linalg.norm(ring, axis=-1).max()
    t = np.linspace(0.0, 2.0 * np.pi, 361)
    ax.fill(wg[:, 0], wg[:, 1], color=COLOURS["wg"], alpha=0.18, lw=0)
    ax.plot(wg[:, 0], wg[:, 1], color=COLOURS["wg"], lw=1.4, label="wave generator (actual profile)")
    ax.fill(
        np.concatenate([ring[:, 0], ring_out * np.cos(t[::-1])]),
        np.concatenate([ring[:, 1], ring_out * np.sin(t[::-1])]),
        color=COLOURS["ring"], alpha=0.12, lw=0,
    )
    ax.plot(ring[:, 0], ring[:, 1], color=COLOURS["ring"], lw=1.4, label="ring gear (actual profile)")
    ax.plot(rc * np.cos(t), rc * np.sin(t), ls=":", color="0.5", lw=0.8, label=f"distribution circle rc = {rc:g} mm")
    # Body-frame markers so that the rotation of each member is visible.
    ax.plot([0, 0.5 * design.base_radius * math.cos(phi)], [0, 0.5 * design.base_radius * math.sin(phi)], color=COLOURS["wg"], lw=1)
    ax.plot(
        [ring_out / 1.08 * math.cos(eta), ring_out * math.cos(eta)],
        [ring_out / 1.08 * math.sin(eta), ring_out * math.sin(eta)],
        color=COLOURS["ring"], lw=2,
    )

    o1, o2 = state.O1[0], state.O2[0]
    lift = state.lift[0]
    for j in range(design.movable_teeth):
        c = COLOURS["lift"] if lift[j] else COLOURS["roller"]
        ax.plot([o2[j, 0], o1[j, 0]], [o2[j, 1], o1[j, 1]], color=COLOURS["rod"], lw=2.2, solid_capstyle="round")
        ax.add_patch(Circle(o1[j], r, fc=c, ec="k", lw=0.8, alpha=0.55))
        ax.plot(*o2[j], "ko", ms=4)
        ax.plot(*o1[j], "k.", ms=3)
    ax.plot([], [], color=COLOURS["rod"], lw=2.2, label="swing rods, pivots O2 (black dots)")
    ax.add_patch(Circle((0, 0), 0, fc=COLOURS["lift"], alpha=0.55, label="roller in lift (driving)"))
    ax.add_patch(Circle((0, 0), 0, fc=COLOURS["roller"], alpha=0.55, label="roller in return"))
    if normals:
        length = NORMAL_ARROW_FRACTION * r
        m, n = state.M[0], state.N[0]
        nh, nk = state.n_H[0], state.n_K[0]
        kw = dict(angles="xy", scale_units="xy", scale=1.0, width=0.003, zorder=5)
        ax.quiver(m[:, 0], m[:, 1], length * nh[:, 0], length * nh[:, 1], color=COLOURS["wg"], label="normal n_H at M", **kw)
        ax.quiver(n[:, 0], n[:, 1], length * nk[:, 0], length * nk[:, 1], color=COLOURS["ring"], label="normal n_K at N", **kw)
        ax.plot(m[:, 0], m[:, 1], "o", color=COLOURS["wg"], ms=2.5)
        ax.plot(n[:, 0], n[:, 1], "o", color=COLOURS["ring"], ms=2.5)
    ax.plot(0, 0, "k+", ms=10)
    ax.set_aspect("equal")
    ax.set_xlim(-ring_out, ring_out)
    ax.set_ylim(-ring_out, ring_out)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(
        title
        or (
            f"Swing-rod movable teeth drive at WG angle {math.degrees(phi):.1f} deg "
            f"(ring {math.degrees(eta):.2f} deg)\nZk={design.ring_teeth}, Zh={design.waves}, Zb={design.movable_teeth}, "
            f"i={design.signed_ratio:g}, A={design.swing_coefficient:g} rad, {design.motion_law}"
        )
    )
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, framealpha=0.9)
    ax.grid(True, lw=0.3, alpha=0.5)
    return fig


def plot_profiles(design, ax=None, *, title: str | None = None):
    """Draw the pitch curves and actual profiles of the WG and the ring in their body frames.

    Parameters
    ----------
    design : Design
    ax : matplotlib Axes, optional
    title : str, optional

    Returns
    -------
    matplotlib Figure
    """
    fig, ax = _axes(ax)
    checks = profile_checks(design)
    for member, name in (("wg", "wave generator"), ("ring", "ring gear")):
        act = _whole_member(design, member, "actual")
        pit = _whole_member(design, member, "pitch")
        radius = checks.wg_min_curvature_radius_mm if member == "wg" else checks.ring_min_curvature_radius_mm
        ax.plot(act[:, 0], act[:, 1], color=COLOURS[member], lw=1.5, label=f"{name}: actual profile (min pitch radius of curvature {radius:.2f} mm)")
        ax.plot(pit[:, 0], pit[:, 1], color=COLOURS[member], lw=0.8, ls="--", label=f"{name}: pitch curve (roller centre)")
    ax.plot(0, 0, "k+", ms=10)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    status = "; ".join(checks.messages()) if checks.undercut else f"no undercut (roller r = {design.roller_radius:g} mm)"
    ax.set_title(title or f"Profiles in the body frames, Zk={design.ring_teeth}, Zh={design.waves}, A={design.swing_coefficient:g} rad\n{status}", fontsize=9)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.9)
    ax.grid(True, lw=0.3, alpha=0.5)
    return fig


def save_figure(fig, path, dpi: int = 150, *, where: str = "path", tight: bool = True, close: bool = False,
                formats: tuple | None = ("png", "svg")) -> None:
    """Save a figure; the format follows the extension (one of ``formats``; ``None``: any Matplotlib writes).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or Path
        The file to write.
    dpi : int
        Resolution of a PNG [dots per inch].
    where : str
        The name the caller knows ``path`` by (a CLI passes its option, e.g. ``"--plot"``), used in
        the error message.
    tight : bool
        Crop the figure to its drawn content.
    close : bool
        Close the figure afterwards (frees its memory under pyplot).
    formats : tuple of str or None
        The extensions accepted; ``None`` leaves the check to Matplotlib (a CLI has checked already).
    """
    from pathlib import Path

    from swingdrive.exceptions import ConfigError

    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if formats is not None and fmt not in formats:
        raise ConfigError(f"{where}={str(path)!r}: the extension must be {' or '.join('.' + f for f in formats)}")
    try:
        fig.savefig(path, dpi=dpi, bbox_inches="tight" if tight else None, format=fmt or None)
    except OSError as exc:
        raise ConfigError(f"{where}={str(path)!r}: cannot write the file ({exc.strerror or exc})") from None
    finally:
        if close:
            import matplotlib.pyplot as plt

            plt.close(fig)
