"""The virtual rig for the datasheet tests, driven by the loaded-drive model (MODEL.md sect. 9).

* **Hysteresis test**: the input locked at one WG position ``phi``; the torque–angle curve of the model at
  that position, ``angle(T) = -dtheta(phi, T)`` [arcmin] (the ring's wind-up, positive with the torque), is
  tabulated densely from :func:`swingdrive.load.solve_load` on each side of zero torque, with the free
  play of :func:`swingdrive.load.solver.zero_torque_interval` as a jump at ``T = 0`` (backlash) or the
  preloaded zero-torque state. The test schedule, a Coulomb friction (the model is frictionless: a
  friction torque opens the loop), torque-sensor noise, angle noise, quantisation and the output
  encoder's systematic error (:func:`swingdrive.rig.synth.encoder_error`, periodic in the shaft angle) are
  those of :mod:`swingdrive.rig.loops`.
* **Bidirectional test**: forward, the drive transmits ``+T`` (the load resists the motion) and the
  output deviates by ``dtheta(phi, +T)``; backward by ``dtheta(phi, -T)``; the input and output encoders'
  systematic errors add the deviation they cause (``-e_in(phi) / i`` and ``s e_out(eta)``).

Each function also returns the model's own figures for the same conditions (``truth``), which the
analysis of the simulated recording must give back (``tests/test_rig_virtual_tests.py``).
"""

from __future__ import annotations

import numpy as np

from swingdrive.rig.loops import BidirectionalTest, LoopTest, simulate_bidirectional, simulate_loop
from swingdrive.rig.synth import encoder_error

RAD_PER_ARCMIN = np.pi / 10800.0
from swingdrive.constants import RAD_PER_ARCSEC  # noqa: E402

TABLE_POINTS = 2001  # torques per side of the tabulated curve: 0.05 % of the peak apart, a tenth of the
# analysis' reading window, so that linear interpolation between them stays far below the noise
TE_STEP_DEG = 0.25  # WG step of the loaded deviation over a ring revolution (120th order: 12 points per cycle)


def model_torque_angle(design, load, errors=None, *, model: str = "exact", wg_angle_deg: float = 0.0, peak_Nm: float):
    """The model's torque–angle curve at one WG position as a function ``curve(T [N m]) -> [arcmin]``."""
    from swingdrive.load import solve_load
    from swingdrive.load.solver import tooth_set, zero_torque_interval

    phi = np.radians([wg_angle_deg])
    t_pos = np.linspace(0.0, peak_Nm, TABLE_POINTS)[1:]
    sol = solve_load(design, load, phi, np.concatenate([-t_pos[::-1], t_pos]), errors, model)
    a = -sol.dtheta[0] / RAD_PER_ARCMIN
    a_neg, a_pos = a[: t_pos.size][::-1], a[t_pos.size:]  # by |T| ascending
    lo, hi = zero_torque_interval(tooth_set(design, load, phi, errors, model))
    if hi[0] > lo[0]:  # free play: forward contact at dtheta = lo, reverse at dtheta = hi
        z_pos, z_neg = -lo[0] / RAD_PER_ARCMIN, -hi[0] / RAD_PER_ARCMIN
    else:
        z_pos = z_neg = float(-solve_load(design, load, phi, [0.0], errors, model).dtheta[0, 0] / RAD_PER_ARCMIN)
    tp = np.concatenate(([0.0], t_pos))
    vp, vn = np.concatenate(([z_pos], a_pos)), np.concatenate(([z_neg], a_neg))

    def curve(x):
        x = np.asarray(x, float)
        return np.where(x > 0, np.interp(x, tp, vp), np.interp(-x, tp, vn))

    return curve


def simulate_hysteresis_model(design, load, errors=None, *, model: str = "exact", wg_angle_deg: float = 0.0,
                              rated_torque_Nm: float | None = None, test: LoopTest | None = None,
                              encoder_accuracy_arcsec: float = 0.0, harmonics: int = 3):
    """A virtual hysteresis test of the loaded-drive model.

    Parameters
    ----------
    design : Design
    load : LoadSpec
    errors : ErrorSet, optional
    model : {"exact", "linear", "paper"}
        Model of each tooth's kinematic TE.
    wg_angle_deg : float
        WG position at which the input is locked [deg].
    rated_torque_Nm : float, optional
        ``T_R`` [N m]; default ``load.rated_torque``, else the torque capacity.
    test : LoopTest, optional
        Schedule and instruments; default 3 cycles through ``+-T_R``. Its ``peak_torque_Nm`` is used.
    encoder_accuracy_arcsec : float
        Output encoder's systematic error, extreme value [arcsec].
    harmonics : int
        Harmonics of that error per shaft revolution.

    Returns
    -------
    rec : dict
        Columns ``time_s``, ``output_deg``, ``torque_Nm`` (and the noise-free ``true_*``).
    truth : dict
        The model's ``rated_torque_Nm``, ``lost_motion_arcmin``, ``rigidity_Nm_per_arcmin``,
        ``backlash_arcmin`` at that position (:func:`swingdrive.load.datasheet`).
    """
    from swingdrive.load import datasheet

    phi = np.radians([wg_angle_deg])
    if rated_torque_Nm is None and load.rated_torque is None:
        from swingdrive.load import torque_capacity

        rated_torque_Nm = torque_capacity(design, load, errors, model, wg_angle=phi)
    if rated_torque_Nm is not None:
        from dataclasses import replace

        load = replace(load, rated_torque=float(rated_torque_Nm))
    ds = datasheet(design, load, errors, model, wg_angle=phi, n_torque=3, te_wg_angle=phi)
    t_r = ds.rated_torque_Nm
    test = test or LoopTest(peak_torque_Nm=t_r)
    base = model_torque_angle(design, load, errors, model=model, wg_angle_deg=wg_angle_deg, peak_Nm=test.peak_torque_Nm)
    rng = np.random.default_rng(np.random.SeedSequence(test.seed).spawn(3)[2])
    e_out = encoder_error(encoder_accuracy_arcsec, harmonics, rng)

    def curve(x):
        a = base(x)
        return a + 60.0 * e_out(test.angle_offset_deg + a / 60.0)  # the encoder's error where it reads [arcmin]

    truth = {"rated_torque_Nm": t_r, "lost_motion_arcmin": float(ds.position_lost_motion_arcmin[0]),
             "rigidity_Nm_per_arcmin": float(ds.position_rigidity_Nm_per_arcmin[0]),
             "backlash_arcmin": float(ds.position_backlash_arcmin[0]), "wg_angle_deg": wg_angle_deg}
    return simulate_loop(curve, test), truth


def simulate_bidirectional_model(design, load, errors=None, *, model: str = "exact", load_torque_Nm: float | None = None,
                                 test: BidirectionalTest = BidirectionalTest(), input_accuracy_arcsec: float = 0.0,
                                 output_accuracy_arcsec: float = 0.0, harmonics: int = 3):
    """A virtual bidirectional TE test of the loaded-drive model.

    Parameters
    ----------
    design, load, errors, model
        As :func:`simulate_hysteresis_model`.
    load_torque_Nm : float, optional
        The running load [N m] that resists the motion both ways; default ``load.torque``.
    test : BidirectionalTest
    input_accuracy_arcsec, output_accuracy_arcsec : float
        Encoders' systematic errors, extreme values [arcsec].
    harmonics : int

    Returns
    -------
    rec : dict
        ``time_s``, ``input_deg``, ``output_deg``.
    truth : dict
        The model's ``accuracy_forward_arcsec``, ``accuracy_backward_arcsec`` (peak-to-peak of
        ``dtheta(phi, +-T)`` over a ring revolution), ``lost_motion_in_motion_arcsec`` (mean of
        ``dtheta(phi, -T) - dtheta(phi, +T)``), without the encoders.
    """
    from swingdrive.load import solve_load
    from swingdrive.te.api import ring_revolution

    torque = float(load.torque if load_torque_Nm is None else load_torque_Nm)
    si = float(design.signed_ratio)
    i, s = abs(si), (1.0 if si > 0 else -1.0)
    phi = ring_revolution(design, TE_STEP_DEG)
    sol = solve_load(design, load, phi, [torque, -torque], errors, model)
    d_f, d_b = sol.dtheta[:, 0] / RAD_PER_ARCSEC, sol.dtheta[:, 1] / RAD_PER_ARCSEC
    period = 360.0 * i
    grid = np.concatenate((np.degrees(phi), [period]))
    rng_i, rng_o = (np.random.default_rng(q) for q in np.random.SeedSequence(test.seed).spawn(4)[2:])
    e_in = encoder_error(input_accuracy_arcsec, harmonics, rng_i)
    e_out = encoder_error(output_accuracy_arcsec, harmonics, rng_o)

    def make(d):
        closed = np.concatenate((d, d[:1]))

        def dev(p):
            p = np.asarray(p, float)
            return (np.interp(np.mod(p, period), grid, closed) - 3600.0 * e_in(p) / i + s * 3600.0 * e_out(p / si))

        return dev

    truth = {"load_torque_Nm": torque, "accuracy_forward_arcsec": float(np.ptp(d_f)), "accuracy_backward_arcsec": float(np.ptp(d_b)),
             "lost_motion_in_motion_arcsec": float(np.mean(d_b - d_f))}
    truth["transmission_accuracy_arcsec"] = max(truth["accuracy_forward_arcsec"], truth["accuracy_backward_arcsec"])
    return simulate_bidirectional(make(d_f), make(d_b), si, test), truth
