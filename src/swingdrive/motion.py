"""Swing-rod motion laws: how the rod swings as the wave generator turns.

The paper does not state its motion law (Wei 2020, sect. 5 only gives the swing coefficient
A = 0.18). The model contract (MODEL.md sect. 3) fixes the form ``beta(u) = beta0 + A*m(u)``:
``m`` rises from 0 at the dwell ``u = 0`` to 2 at ``u = pi`` and falls back symmetrically, so ``A``
[rad] is the semi-amplitude of the swing. Three laws share those end values and zero end velocity:

- ``harmonic``  (default) ``m = 1 - cos u``;
- ``cycloidal`` (sinusoidal acceleration) ``m = 2 (s - sin(2 pi s) / (2 pi))``, ``s = u/pi``;
- ``quintic``   (3-4-5 polynomial) ``m = 2 (10 s^3 - 15 s^4 + 6 s^5)``.

The return interval ``(pi, 2 pi)`` mirrors the lift. Every function here is vectorised and
returns ``m`` and its first two derivatives with respect to the phase ``u`` [rad], which the
profile curvature (undercut) and the kinematics need.
"""

from __future__ import annotations

import numpy as np

MOTION_LAWS = ("harmonic", "cycloidal", "quintic")


def _mirrored_fraction(u):
    """Return ``s`` in [0, 1] (fraction of the lift) and ``sign`` (+1 lift, -1 return)."""
    w = np.mod(u, 2.0 * np.pi)
    lift = w <= np.pi
    s = np.where(lift, w, 2.0 * np.pi - w) / np.pi
    return s, np.where(lift, 1.0, -1.0)


def motion_law(u, law: str = "harmonic"):
    """Normalised swing ``m(u)`` and its derivatives.

    Parameters
    ----------
    u : array_like
        Tooth phase [rad], unwrapped or not (MODEL.md sect. 2).
    law : {"harmonic", "cycloidal", "quintic"}

    Returns
    -------
    m, dm, d2m : ndarray
        ``m`` [-] in [0, 2], ``dm/du`` [1/rad], ``d2m/du2`` [1/rad^2].
    """
    u = np.asarray(u, dtype=float)
    if law == "harmonic":
        return 1.0 - np.cos(u), np.sin(u), np.cos(u)
    s, sign = _mirrored_fraction(u)
    if law == "cycloidal":
        two_pi_s = 2.0 * np.pi * s
        m = 2.0 * (s - np.sin(two_pi_s) / (2.0 * np.pi))
        dm_ds = 2.0 * (1.0 - np.cos(two_pi_s))
        d2m_ds2 = 4.0 * np.pi * np.sin(two_pi_s)
    elif law == "quintic":
        m = 2.0 * (10 * s**3 - 15 * s**4 + 6 * s**5)
        dm_ds = 60.0 * s**2 * (1.0 - s) ** 2
        d2m_ds2 = 2.0 * (60 * s - 180 * s**2 + 120 * s**3)
    else:
        raise ValueError(f"motion_law={law!r}: unknown, choose one of {', '.join(MOTION_LAWS)}")
    return m, sign * dm_ds / np.pi, d2m_ds2 / np.pi**2
