"""Transmission error of a drive: one entry point over the three models and three combinations.

``transmission_error`` is what the CLI, the studies and the web app call. ``influence_matrix``
exposes the linearity of the ``paper`` and ``linear`` models: the drive's TE at every angle as a
matrix times the parameter vector of :meth:`ErrorSet.to_vector`, the basis of the fast Monte
Carlo (:mod:`swingdrive.analysis.tolerance`) and of identification from rig data.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from swingdrive.constants import COMBINES, FIRST_ORDER_MODELS, LINEAR_COMBINES, MODELS, TE_STEP_DEG
from swingdrive.exceptions import ConfigError
from swingdrive.te.combine import combine_teeth
from swingdrive.te.errors import ErrorSet, parameter_groups, parameter_names
from swingdrive.te.first_order import first_order_coefficients
from swingdrive.te.per_tooth import per_tooth_te
from swingdrive.validation import check_choice, is_integer

DEFAULT_STEP_DEG = TE_STEP_DEG  # WG step [deg]: 4320 points per ring revolution of the paper drive, which
# resolves the 12 ring-tooth peaks with ~360 points each (swingdrive.constants).


def ring_revolution(design, step_deg: float = DEFAULT_STEP_DEG) -> np.ndarray:
    """WG angles [rad] covering one ring revolution (``i`` WG turns) at ``step_deg`` [deg]."""
    if not np.isfinite(step_deg) or step_deg <= 0:
        raise ConfigError(f"step_deg={step_deg}: must be a positive number of degrees")
    n = int(round(360.0 * design.ratio / step_deg))
    if n < 2 or n > 20_000_000:
        raise ConfigError(f"step_deg={step_deg}: gives {n} points per ring revolution; choose 2 to 2e7")
    check_tooth_points(n, design.movable_teeth, f"step_deg={step_deg:g}",
                       f"choose step_deg >= {360.0 * design.ratio * design.movable_teeth / MAX_TOOTH_POINTS:.3g}")
    return np.radians(np.arange(n) * step_deg)


MAX_TOOTH_POINTS = 4_000_000  # grid points x teeth of one TE run: ~1.6 GB for the linear model (~400 B each, measured)


def check_tooth_points(points: int, teeth: int, where: str, advice: str) -> None:
    """Refuse a run whose memory (points x teeth) would exceed :data:`MAX_TOOTH_POINTS`."""
    if points * teeth > MAX_TOOTH_POINTS:
        raise ConfigError(f"{where}: {points} points x {teeth} teeth = {points * teeth:.3g} tooth-points, more than the "
                          f"{MAX_TOOTH_POINTS:.0e} one run may hold (memory); {advice}")


@dataclass
class TEResult:
    """TE of a drive over WG angles.

    Attributes
    ----------
    wg_angle : ndarray [rad]
    ring_angle : ndarray [rad]: nominal ring angle ``phi / (s i)``.
    te : ndarray [rad]: ``s (eta_actual - eta_nominal)``, positive = output leads; 0 where invalid.
    valid : ndarray of bool: False at dwell points (first-order models), non-converged points (exact)
        or where no tooth drives.
    jam : ndarray of bool: ``rigid`` only.
    per_tooth : ndarray [rad] (n_phi, n_teeth); ``per_tooth_valid`` its mask.
    """

    model: str
    combine: str
    wg_angle: np.ndarray
    ring_angle: np.ndarray
    te: np.ndarray
    valid: np.ndarray
    jam: np.ndarray
    per_tooth: np.ndarray
    per_tooth_valid: np.ndarray
    teeth: np.ndarray
    info: dict = field(default_factory=dict)

    @property
    def te_deg(self):
        return np.degrees(self.te)

    @property
    def te_arcsec(self):
        return np.degrees(self.te) * 3600.0

    def peak_to_peak(self) -> float:
        """Peak-to-peak TE over the valid points [rad]."""
        v = self.te[self.valid]
        return float(v.max() - v.min()) if v.size else float("nan")

    def max_abs(self) -> float:
        v = self.te[self.valid]
        return float(np.abs(v).max()) if v.size else float("nan")

    def plot(self, ax=None, *, unit: str = "arcsec", label: str | None = None):
        """Draw the TE [arcsec, or ``unit="deg"``] against the ring angle [deg]; returns the Axes.

        Masked points (dwell points, unsolved points) are gaps. See :func:`swingdrive.plot.te_plots.plot_te`.
        """
        from swingdrive.plot.te_plots import plot_te

        return plot_te(self, ax, label=label, unit=unit)

    def to_dict(self) -> dict:
        """Plain values: ``model``, ``combine`` and one entry per WG angle (angles [deg], TE [deg] and [arcsec])."""
        return {
            "model": self.model,
            "combine": self.combine,
            "points": [
                {
                    "wg_angle_deg": float(np.degrees(p)),
                    "ring_angle_deg": float(np.degrees(q)),
                    "te_deg": float(np.degrees(t)) if ok else None,
                    "te_arcsec": float(np.degrees(t) * 3600.0) if ok else None,
                    "valid": bool(ok),
                    **({"jam": bool(j)} if self.combine == "rigid" else {}),
                }
                for p, q, t, ok, j in zip(self.wg_angle, self.ring_angle, self.te, self.valid, self.jam)
            ],
        }


def _teeth_for(design, combine, tooth):
    if combine == "single":
        if not is_integer(tooth) or not 0 <= tooth < design.movable_teeth:
            raise ConfigError(f"tooth={tooth!r}: must be an integer in [0, {design.movable_teeth - 1}]")
        return np.array([int(tooth)])
    return np.arange(design.movable_teeth)


def transmission_error(design, errors: ErrorSet | None = None, wg_angle=None, *, model: str = "linear",
                       combine: str = "loaded", tooth: int = 0, step_deg: float = DEFAULT_STEP_DEG,
                       load=None) -> TEResult:
    """Transmission error of the drive (MODEL.md sect. 6-7).

    Parameters
    ----------
    design : Design
    errors : ErrorSet, optional
        Component errors (default none: TE is identically zero).
    wg_angle : array_like, optional
        WG angles [rad]; default one ring revolution at ``step_deg``.
    model : {"paper", "linear", "exact"}
    combine : {"single", "rigid", "loaded"}
    tooth : int
        The tooth followed with ``combine="single"``.
    step_deg : float
        WG step [deg] of the default grid.
    load : swingdrive.load.LoadSpec, optional
        ``combine="loaded"`` only: contact law, materials and the transmitted torque ``load.torque``
        [N·m] (default :class:`~swingdrive.load.LoadSpec`: 20 N·m, Hertz law, steel). The TE is then
        the ring deviation of the elastic equilibrium (MODEL.md sect. 9, :func:`swingdrive.load.solve_load`),
        wind-up included: negative = ring behind.
    """
    check_choice("model", model, MODELS)
    check_choice("combine", combine, COMBINES)
    errors = ErrorSet.zero(design) if errors is None else errors
    phi = ring_revolution(design, step_deg) if wg_angle is None else np.atleast_1d(np.asarray(wg_angle, dtype=float))
    if not np.all(np.isfinite(phi)):
        raise ConfigError("wg_angle: must be finite")
    teeth = _teeth_for(design, combine, tooth)
    if wg_angle is not None:
        check_tooth_points(phi.size, len(teeth), "wg_angle", "give fewer angles")
    pt, pv, state = per_tooth_te(design, errors, phi, teeth, model)
    info = {}
    if combine == "loaded":
        from swingdrive.load.solver import solve_tooth_set, tooth_set_from_te
        from swingdrive.load.spec import LoadSpec

        load = LoadSpec() if load is None else load
        sol = solve_tooth_set(tooth_set_from_te(design, load, state, pt, pv, errors), load, [load.torque])
        ok = sol.converged[:, 0].copy()  # False where no tooth can carry the torque (one tooth in return)
        te, jam = np.where(ok, sol.dtheta[:, 0], 0.0), np.zeros(len(phi), dtype=bool)
        info.update(load_torque_Nm=float(load.torque), contact_law=load.contact_law,
                    teeth_loaded_min=int(sol.teeth_loaded.min()), teeth_loaded_max=int(sol.teeth_loaded.max()))
    else:
        te, ok, jam = combine_teeth(pt, state, pv, combine)
    if model == "exact":
        from swingdrive.te.first_order import valid_mask

        # tooth-points outside the dwell masks where no contact exists: added material wedges the
        # roller near a dwell, where turning the ring cannot relieve it
        info["unsolved_tooth_points"] = int((valid_mask(design, state) & ~pv).sum())
    return TEResult(model, combine, phi, phi / design.signed_ratio, te, ok, jam, pt, pv, teeth, info)


@dataclass
class Influence:
    """Drive TE as a linear map: ``te = coeffs @ params`` [rad], params in mm (see :attr:`names`)."""

    model: str
    combine: str
    wg_angle: np.ndarray
    coeffs: np.ndarray  # (n_phi, n_params) [rad/mm]
    valid: np.ndarray
    names: list
    groups: list
    wg_orders: tuple
    offset: np.ndarray | None = None  # (n_phi,) [rad] ``loaded``: the error-free drive's TE at the load
    # torque (wind-up and mesh ripple); the linearised loaded TE is ``offset + coeffs @ params``
    load_torque_Nm: float | None = None


def influence_matrix(design, wg_angle=None, *, model: str = "linear", combine: str = "loaded", tooth: int = 0,
                     wg_orders=(), step_deg: float = DEFAULT_STEP_DEG, load=None) -> Influence:
    """Influence coefficients of every error parameter on the drive's TE.

    ``single`` is linear in the errors. ``loaded`` is linearised about the error-free drive's
    elastic equilibrium at ``load.torque`` (MODEL.md sect. 9): a change ``dg_j`` of tooth ``j``'s
    gap moves the ring by ``sum_j w_j dg_j / OT_s,j`` with ``w_j = k_j / sum k`` the tangent contact
    stiffnesses of the loaded teeth (:func:`swingdrive.load.solver.tangent_weights`); the gaps come
    from the linear model where the TE model masks a tooth, so the dwell teeth keep their share.
    ``te = offset + coeffs @ params`` to first order; exact as long as no tooth changes from loaded
    to unloaded and the contact law is linear. ``rigid`` takes a maximum and is evaluated per
    assembly instead.
    """
    check_choice("model", model, FIRST_ORDER_MODELS)
    check_choice("combine", combine, LINEAR_COMBINES)
    phi = ring_revolution(design, step_deg) if wg_angle is None else np.atleast_1d(np.asarray(wg_angle, dtype=float))
    teeth = _teeth_for(design, combine, tooth)
    # loaded with the linear model needs only the unmasked coefficients (the gaps below)
    c = first_order_coefficients(design, phi, teeth, model, mask=not (combine == "loaded" and model == "linear"))
    per = c.matrix(design, tuple(wg_orders))  # (n_phi, n_teeth, n_params)
    if combine == "single":
        coeffs, valid = per[:, 0, :], c.valid[:, 0]
        offset, torque = None, None
    else:
        from swingdrive.load.solver import tangent_weights, tooth_set_from_te
        from swingdrive.load.spec import LoadSpec

        load = LoadSpec() if load is None else load
        torque = float(load.torque)
        ts = tooth_set_from_te(design, load, c.state)
        w, offset = tangent_weights(ts, load, torque)
        # gap coefficients [mm/mm]: OT_s times the per-tooth TE coefficients where the model is valid,
        # the linear gap of each unit error where it masks the tooth
        arm = ts.arm
        gaps = arm[..., None] * per
        if model != "linear" and not c.valid.all():
            lin = arm[..., None] * first_order_coefficients(design, phi, teeth, "linear", mask=False).matrix(
                design, tuple(wg_orders))
            gaps = np.where(c.valid[..., None], gaps, lin)
        with np.errstate(invalid="ignore", divide="ignore"):
            per_arm = np.where(arm != 0, w / np.where(arm != 0, arm, 1.0), 0.0)
        coeffs = np.einsum("pt,ptk->pk", per_arm, gaps)
        valid = w.sum(axis=1) > 0
    return Influence(model, combine, phi, coeffs, valid, parameter_names(design, wg_orders),
                     parameter_groups(design, wg_orders), tuple(wg_orders), offset, torque)
