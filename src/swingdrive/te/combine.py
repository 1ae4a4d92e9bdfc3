"""From one tooth to the drive (MODEL.md sect. 7 and 9): ``single``, ``rigid`` and ``loaded``.

- ``single``: one tooth through its whole cycle, lift and return, as the paper draws its curves
  (Wei 2020, Fig. 6).
- ``rigid``: the **no-load limit** (``T -> 0+`` of the loaded drive when nothing interferes). Only
  teeth in their lift interval push the ring, each can push but not pull, so the ring sits where
  the most advanced of them puts it: ``max_j TE_j`` over driving teeth. Teeth in their return
  interval are pushed back by the ring against the WG; a ring ahead of what one of them allows
  would make that roller enter the WG. Such points, where no ring position satisfies every tooth
  within :data:`JAM_TOL_RAD`, are reported as jams: in a real (elastic) drive they are preload,
  which only ``loaded`` describes.
- ``loaded``: the elastic, frictionless equilibrium of the ring under the transmitted torque
  ``[load] torque`` (MODEL.md sect. 9), solved by :mod:`swingdrive.load.solver` and called from
  :func:`swingdrive.te.api.transmission_error`. Teeth share the load through their contact
  stiffnesses (rod factor ``(O2V/O2U)^2`` included), teeth that lose contact carry nothing, and the
  TE includes the elastic wind-up.

:func:`loaded_weights` and the ``"loaded"`` branch of :func:`combine_teeth` keep the weighting of
MODEL.md sect. 7 (``OT^2``, every lift tooth, wind-up left out), superseded by MODEL.md sect. 9; they are
kept only so that ``docs/load.md`` can measure how far that approximation is from the equilibrium.

Teeth at a dwell point (masked by the first-order models, or non-converged in the exact model)
drive nothing in ``rigid``.
"""

from __future__ import annotations

import numpy as np

from swingdrive.constants import COMBINES

JAM_TOL_RAD = 1e-9  # [rad] ~0.2 milli-arcsec: numerical noise of the exact solver, far below any tolerance


def loaded_weights(state, valid):
    """Superseded (MODEL.md sect. 7): weights ``OT_j^2`` of the driving (lift, valid) teeth; zero elsewhere."""
    return np.where(valid & state.lift, state.OT**2, 0.0)


def combine_teeth(per_tooth, state, valid, combine: str):
    """Combine per-tooth TE [rad] ``(n_phi, n_teeth)`` into the drive's TE.

    Returns
    -------
    te : ndarray (n_phi,) [rad]
    ok : ndarray of bool (n_phi,): a driving tooth exists (and, for ``single``, the tooth is valid)
    jam : ndarray of bool (n_phi,): ``rigid`` only, no ring position satisfies every tooth
    """
    n_phi = per_tooth.shape[0]
    jam = np.zeros(n_phi, dtype=bool)
    if combine == "single":
        if per_tooth.shape[1] != 1:
            raise ValueError("combine='single' takes exactly one tooth")
        return np.where(valid[:, 0], per_tooth[:, 0], 0.0), valid[:, 0].copy(), jam
    driving = valid & state.lift
    ok = driving.any(axis=1)
    if combine == "rigid":
        lead = np.where(driving, per_tooth, -np.inf).max(axis=1)
        returning = valid & ~state.lift
        limit = np.where(returning, per_tooth, np.inf).min(axis=1)
        jam = ok & (lead > limit + JAM_TOL_RAD)
        return np.where(ok, lead, 0.0), ok, jam
    if combine == "loaded":
        w = loaded_weights(state, valid)
        total = w.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            te = np.where(ok, (w * np.where(valid, per_tooth, 0.0)).sum(axis=1) / total, 0.0)
        return te, ok, jam
    raise ValueError(f"combine={combine!r}: choose one of {', '.join(COMBINES)}")
