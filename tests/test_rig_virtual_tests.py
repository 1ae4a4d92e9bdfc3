"""Round trip through the virtual rig: the loaded-drive model (swingdrive.load) -> a simulated test recording
-> the rig analysis gives back the model's lost motion, rigidity, backlash and transmission accuracy.

The model's figures come from :func:`swingdrive.load.datasheet` at the same WG position (hysteresis test)
or from ``dtheta(phi, +-T)`` over a ring revolution (bidirectional test); the analysis never sees them.
"""

import numpy as np
import pytest

from swingdrive.config import errors_from_table, load_config
from swingdrive.rig.bidirectional import analyze_bidirectional
from swingdrive.rig.hysteresis import analyze_hysteresis
from swingdrive.rig.loops import BidirectionalTest, LoopTest
from swingdrive.rig.virtual_tests import (
    simulate_bidirectional_model,
    simulate_hysteresis_model,
)

CFG = load_config(None)
T_R = 150.0  # [N m], below the paper's drive's torque capacity (~200 N m at 1500 MPa)


def recorded(rec):
    return {k: v for k, v in rec.items() if not k.startswith("true_")}


@pytest.mark.parametrize("wg_profile", [-0.003, 0.003])
def test_hysteresis_round_trip_recovers_the_model(wg_profile):
    # a WG undersize (-3 um) gives backlash, an oversize preload (issue 9); the Hertz law makes the curve
    # nonlinear. Frictionless, noise-free: only the reading method stands between model and measurement.
    err = errors_from_table({"wg_profile": wg_profile}, CFG.design, None)
    rec, truth = simulate_hysteresis_model(CFG.design, CFG.load, err, rated_torque_Nm=T_R, wg_angle_deg=7.0,
                                           test=LoopTest(peak_torque_Nm=T_R, sample_rate_hz=499.7))
    r = analyze_hysteresis(recorded(rec), T_R)
    if wg_profile < 0:
        assert truth["backlash_arcmin"] > 0.1
    # the model's curve is tabulated every 0.05 % T_R and read with 0.5 % T_R windows: on the Hertz
    # curve (tangent stiffness ~ T^0.1 near contact) the straight two-point reading is within 0.1 %
    assert r.lost_motion_arcmin == pytest.approx(truth["lost_motion_arcmin"], rel=1e-3)
    assert r.rigidity_Nm_per_arcmin == pytest.approx(truth["rigidity_Nm_per_arcmin"], rel=1e-4)
    # frictionless: the loop's width at zero torque is the backlash (MODEL.md sect. 9); the reading at zero
    # torque sits where the Hertz curve is steepest: within 1 % of the backlash, or 0.01' when preloaded
    assert r.hysteresis_loss_arcmin == pytest.approx(truth["backlash_arcmin"], rel=1e-2, abs=1e-2)


def test_hysteresis_round_trip_with_instruments():
    # torque sensor 0.2 % T_R RMS, 1" angle noise, a +-10" output encoder and 2**23 counts per revolution
    test = LoopTest(peak_torque_Nm=T_R, torque_noise_Nm=0.3, angle_noise_arcsec=1.0, counts_per_rev=2**23,
                    angle_offset_deg=200.0, seed=3)
    rec, truth = simulate_hysteresis_model(CFG.design, CFG.load, None, rated_torque_Nm=T_R, test=test,
                                           encoder_accuracy_arcsec=10.0)
    r = analyze_hysteresis(recorded(rec), T_R)
    # one reading (3 cycles, 25-sample windows) has sigma ~ hypot(1"/60, 0.3 N m x 0.02 '/N m) / 5 x 1.6 / 1.7
    # ~ 0.004'; the lost motion carries about one sigma: 0.02' is > 4 sigma. The encoder's error over a
    # 2' twist changes by < 0.01" (its slope is ~ 10" x 3 harmonics per revolution).
    assert r.lost_motion_arcmin == pytest.approx(truth["lost_motion_arcmin"], abs=0.02)
    # rigidity: a 0.9' span of the two halves read to ~0.004' each: 1 %
    assert r.rigidity_Nm_per_arcmin == pytest.approx(truth["rigidity_Nm_per_arcmin"], rel=1e-2)


def test_bidirectional_round_trip_recovers_the_model():
    err = errors_from_table({"wg_eccentricity": {"magnitude": 0.006, "phase_deg": 60},
                             "rod_length": [0.004, -0.003, 0.002, -0.001, -0.002, 0.001, -0.004, 0.003, 0.0, 0.002]},
                            CFG.design, None)
    rec, truth = simulate_bidirectional_model(CFG.design, CFG.load, err, test=BidirectionalTest(runs=2))
    r = analyze_bidirectional(rec, CFG.design)
    # noise-free: the bin means of 0.1 deg and the 0.25 deg model table shift extremes by < 0.1"
    assert r.accuracy_forward_arcsec == pytest.approx(truth["accuracy_forward_arcsec"], abs=0.1)
    assert r.accuracy_backward_arcsec == pytest.approx(truth["accuracy_backward_arcsec"], abs=0.1)
    assert r.lost_motion_in_motion_arcsec == pytest.approx(truth["lost_motion_in_motion_arcsec"], abs=0.01)
    assert truth["lost_motion_in_motion_arcsec"] > 10.0  # the load's wind-up both ways: a real figure
    # with encoders: the output encoder's error is the same both ways, so the difference keeps the model's
    rec, _ = simulate_bidirectional_model(CFG.design, CFG.load, err, test=BidirectionalTest(runs=2, output_noise_arcsec=0.5, seed=2),
                                          output_accuracy_arcsec=10.0, input_accuracy_arcsec=2.0)
    r = analyze_bidirectional(rec, CFG.design)
    assert r.lost_motion_in_motion_arcsec == pytest.approx(truth["lost_motion_in_motion_arcsec"], abs=0.05)
    # the transmission accuracy carries the encoders: within their +-10" and +-2"/6 of the model's
    assert abs(r.transmission_accuracy_arcsec - truth["transmission_accuracy_arcsec"]) < 2 * (10.0 + 2.0 / 6) + 1.0
    assert np.isfinite(r.repeatability_arcsec)


def test_datasheet_test_results_draw_themselves():
    """``.plot()`` of a hysteresis and a bidirectional result draws the result's own numbers."""
    import matplotlib.pyplot as plt

    rec, _ = simulate_hysteresis_model(CFG.design, CFG.load, None, rated_torque_Nm=T_R, wg_angle_deg=7.0,
                                       test=LoopTest(peak_torque_Nm=T_R, sample_rate_hz=499.7))
    r = analyze_hysteresis(recorded(rec), T_R)
    fig = r.plot()
    assert len(fig.axes) >= 2 and all(ax.lines or ax.collections for ax in fig.axes[:2])
    rec, _ = simulate_bidirectional_model(CFG.design, CFG.load, None, test=BidirectionalTest(runs=2))
    b = analyze_bidirectional(rec, CFG.design)
    fig = b.plot()
    ys = [ln.get_ydata() for ln in fig.axes[0].lines]
    assert any(np.allclose(y, b.forward_arcsec[0]) for y in ys if len(y) == b.forward_arcsec.shape[1])
    plt.close("all")
