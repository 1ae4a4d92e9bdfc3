"""Per-tooth kinematic TE under one of the three models: the dispatch that the drive's TE and the loaded drive share.

Each movable tooth alone, as if it were the only one in mesh (MODEL.md sect. 6): the ring angle
at which tooth ``j`` touches both the wave generator and the ring, minus the nominal one. The
first-order models (``paper``, ``linear``; :mod:`swingdrive.te.first_order`) are linear in the
errors; ``exact`` (:mod:`swingdrive.te.exact`) solves the contact. How the teeth combine into the
drive's TE is a layer above: :func:`swingdrive.te.api.transmission_error` (``single``, ``rigid``)
and the elastic equilibrium of :mod:`swingdrive.load.solver` (``loaded``), which both call
:func:`per_tooth_te`; this module imports neither.
"""

from __future__ import annotations

from swingdrive.te.errors import ErrorSet
from swingdrive.te.first_order import first_order_coefficients


def per_tooth_te(design, errors: ErrorSet, wg_angle, teeth, model: str):
    """Per-tooth TE [rad] ``(n_phi, n_teeth)``, its validity mask and the ideal mesh state.

    Parameters
    ----------
    design : Design
    errors : ErrorSet
        Component errors [mm].
    wg_angle : ndarray
        WG angles [rad] (n_phi,).
    teeth : ndarray of int
        The teeth (n_teeth,).
    model : {"paper", "linear", "exact"}

    Returns
    -------
    te : ndarray [rad] (n_phi, n_teeth), positive = the tooth lets the ring lead
    valid : ndarray of bool (n_phi, n_teeth): False at dwell points or where exact finds no contact
    state : MeshState of the ideal drive at ``wg_angle``
    """
    if model == "exact":
        from swingdrive.te.exact import exact_per_tooth

        return exact_per_tooth(design, errors, wg_angle, teeth)
    coeffs = first_order_coefficients(design, wg_angle, teeth, model)
    return coeffs.evaluate(errors), coeffs.valid, coeffs.state
