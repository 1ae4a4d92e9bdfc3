"""Measured TE from two encoders: recovery of known orders, statistics, sign conventions, drift, periods.

Truth here is the virtual rig (:mod:`swingdrive.rig.synth`) fed with a TE made of known sinusoids; the
rig adds what a real one does (speed ripple, encoder accuracy of Wei 2020 sect. 6, noise, quantisation).
"""

import math

import numpy as np
import pytest

from swingdrive.design import PAPER_DESIGN, Design
from swingdrive.exceptions import ConfigError
from swingdrive.rig.analysis import analyze_arrays, expected_orders, hunting_revolutions, te_from_angles
from swingdrive.rig.synth import EncoderModel, VirtualRig, order_te, simulate, simulate_arrays

D = PAPER_DESIGN
# (order, amplitude [deg], phase [deg]): the magnitudes of the paper's TE (0.01-0.04 deg), at expected orders
ORDERS = [(1, 0.015, 40.0), (6, 0.012, -75.0), (12, 0.020, 100.0), (60, 0.004, 10.0), (120, 0.002, -170.0)]


def analyze(arrays, design=D, **kw):
    return analyze_arrays(arrays["time_s"], arrays["input_deg"], arrays["output_deg"], design,
                          torque_Nm=arrays.get("torque_Nm"), **kw)


@pytest.fixture(scope="module")
def paper_rig():
    """2 s at the paper's conditions: 1600 r/min, +-2"/+-10" encoders, 0.72" counts, noise, 0.2 % speed ripple."""
    rig = VirtualRig(duration_s=2.0, seed=11)
    return analyze(simulate_arrays(order_te(ORDERS, D.signed_ratio), D.signed_ratio, rig))


def test_known_orders_are_recovered_from_a_realistic_recording(paper_rig):
    r = paper_rig
    for order, amp, phase in ORDERS:
        if order == 1:
            continue  # the output encoder's own error sits on order 1, see the next test
        # within 2 %: the input encoder error (+-2" / i = 0.33") lands on orders 6, 12, 18 and is the
        # largest disturbance left after averaging: 0.33"/43" = 0.8 % at order 6
        assert r.amplitude_at(order) == pytest.approx(amp, rel=0.02), order
        # phase within 1 deg (the same disturbance, as an angle: 0.33"/43" rad = 0.45 deg)
        assert abs((r.phase_at(order) - phase + 180) % 360 - 180) < 1.0, order
    # expected orders are labelled as the drive's causes
    labels = {o.order: o.label for o in r.orders}
    assert labels[6.0] == "WG revolution" and labels[120.0].startswith("tooth handovers")


def test_order_one_is_known_only_within_the_output_encoder_accuracy(paper_rig):
    # The output encoder's error is periodic per output revolution and survives synchronous averaging: the
    # measured order-1 amplitude may differ from the true one by up to its rated +-10" (Wei 2020, sect. 6)...
    err_arcsec = abs(paper_rig.amplitude_at(1) - 0.015) * 3600
    assert err_arcsec <= 10.0 + 0.5  # + noise and quantisation (0.5")
    # ... and with a perfect output encoder it is recovered to 1 %.
    ideal = VirtualRig(duration_s=2.0, seed=11, output_encoder=EncoderModel(accuracy_arcsec=0.0, noise_arcsec=0.5))
    r = analyze(simulate_arrays(order_te(ORDERS, D.signed_ratio), D.signed_ratio, ideal))
    assert r.amplitude_at(1) == pytest.approx(0.015, rel=0.01)


def test_peak_to_peak_and_rms_follow_the_injected_signal():
    # Two orders with a closed-form RMS: sqrt(a^2/2 + b^2/2); ideal encoders, fine quantisation, little noise.
    enc = EncoderModel(accuracy_arcsec=0.0, noise_arcsec=0.05)
    rig = VirtualRig(duration_s=1.0, seed=2, input_encoder=enc, output_encoder=enc)
    r = analyze(simulate_arrays(order_te([(12, 0.02, 0.0), (60, 0.005, 0.0)], D.signed_ratio), D.signed_ratio, rig))
    assert r.te_rms_deg == pytest.approx(math.sqrt(0.02**2 / 2 + 0.005**2 / 2), rel=2e-3)  # 0.72" counts / 54"
    # both cosines peak together at theta = 0: p-p = 2 (0.02 + 0.005) minus the shallow trough overlap
    theta = np.radians(np.arange(0, 360, 0.001))
    truth = 0.02 * np.cos(12 * theta) + 0.005 * np.cos(60 * theta)
    assert r.te_peak_to_peak_deg == pytest.approx(np.ptp(truth), rel=0.01)  # 1 %: linear resampling of the order 60 peaks
    assert r.revolutions == 4  # 1 s at 266.7 r/min output: 4.44 revolutions, 4 whole ones


def test_synchronous_averaging_divides_the_noise_as_predicted():
    # With white reading noise only, the amplitude of an order without signal is Rayleigh distributed with the
    # per-coefficient sigma reported as amplitude_sigma_deg: its median is sigma * sqrt(2 ln 2) = 1.177 sigma.
    enc = EncoderModel(accuracy_arcsec=0.0, noise_arcsec=20.0, counts_per_line=1000)
    rig = VirtualRig(duration_s=2.0, seed=5, ripple_fraction=0.0, input_encoder=EncoderModel(accuracy_arcsec=0.0, noise_arcsec=0.0, counts_per_line=1000), output_encoder=enc)
    r = analyze(simulate_arrays(order_te([(12, 0.01, 0.0)], D.signed_ratio), D.signed_ratio, rig))
    noise = np.delete(r.amplitude_deg[1:400], [11])
    ratio = np.median(noise) / r.amplitude_sigma_deg
    # 398 samples of a Rayleigh median: relative scatter ~ 1.1/sqrt(398) = 5.5 %; allow 3 sigma around 1.177.
    assert 0.98 < ratio < 1.37
    assert r.amplitude_at(12) == pytest.approx(0.01, abs=5 * r.amplitude_sigma_deg)


def test_te_sign_output_ahead_is_positive():
    # MODEL.md sect. 2: TE = eta - phi/i, positive = output leads. A ring 0.01 deg ahead of phi/i:
    phi = np.array([0.0, 60.0, 120.0])
    assert np.allclose(te_from_angles(phi, phi / 6 + 0.01, 6.0), 0.01)
    # ring turning opposite (s = -1): nominal eta = -phi/i; ahead in its (negative) direction = more negative
    assert np.allclose(te_from_angles(phi, -phi / 6 - 0.01, -6.0), 0.01)
    # input turning backwards (d = -1): the output is ahead when more negative than phi/i
    assert np.allclose(te_from_angles(-phi, -phi / 6 - 0.01, 6.0, input_direction=-1.0), 0.01)


def _mirror_check(design, rig):
    te = order_te([(12, 0.02, 30.0)], design.signed_ratio)
    r = analyze(simulate_arrays(te, design.signed_ratio, rig), design)
    assert r.amplitude_at(12) == pytest.approx(0.02, rel=0.01)  # 1 %: the encoders' +-2"/+-10" at other orders
    return r


def test_opposite_ring_rotation_and_reversed_input_are_handled():
    opposite = Design(ring_rotation="opposite", ring_teeth=12, waves=2, distribution_radius=48.0, rod_length=12.0,
                      base_radius=40.0, roller_radius=6.0, swing_coefficient=0.1)
    r = _mirror_check(opposite, VirtualRig(duration_s=1.5, seed=4))
    assert r.signed_ratio == -6.0 and r.measured_ratio == pytest.approx(-6.0, rel=1e-4)
    # The phase is relative to the ring angle theta = phi / (s i), the one the synth uses: the same 30 deg.
    assert abs(r.phase_at(12) - 30.0) < 1.0
    back = _mirror_check(D, VirtualRig(duration_s=1.5, seed=4, speed_rpm=-1600.0))
    assert back.input_direction == -1
    assert any("turned clockwise" in n for n in back.notes)


def test_linear_drift_is_removed_on_request():
    # an ideal output encoder, so that order 1 shows the drift's saw-tooth alone
    rig = VirtualRig(duration_s=3.0, seed=8, output_encoder=EncoderModel(accuracy_arcsec=0.0, noise_arcsec=0.5))
    a = simulate_arrays(order_te([(12, 0.01, 0.0)], D.signed_ratio), D.signed_ratio, rig)
    drift_deg_per_s = 0.004  # a slipping coupling: 0.015 deg per output revolution
    a["output_deg"] = np.mod(a["output_deg"] + drift_deg_per_s * a["time_s"], 360.0)
    plain = analyze(a)
    fixed = analyze(a, drift=True)
    per_rev = drift_deg_per_s / (1600.0 / 60.0 / 6.0)
    assert fixed.drift_deg_per_rev == pytest.approx(per_rev, rel=0.01)  # slope of 13 revolution means
    # Without removal the ramp adds its RMS (total rise / sqrt(12)) to the raw TE; with it only the order-12
    # sinusoid (0.01/sqrt(2)) and the encoders' few arcsec (< 1.5 % of it) remain.
    ramp = drift_deg_per_s * plain.revolutions / (1600.0 / 60.0 / 6.0)
    assert fixed.raw_rms_deg == pytest.approx(0.01 / math.sqrt(2), rel=0.03)
    assert plain.raw_rms_deg == pytest.approx(math.hypot(fixed.raw_rms_deg, ramp / math.sqrt(12)), rel=0.03)
    assert fixed.amplitude_at(12) == pytest.approx(0.01, rel=0.01)
    # averaged without removal, the ramp becomes a saw-tooth of p-p = drift per revolution, fundamental p-p/pi
    assert plain.amplitude_at(1) == pytest.approx(per_rev / math.pi, rel=0.02)
    assert fixed.amplitude_at(1) < 0.02 * per_rev / math.pi  # and it is gone
    with pytest.raises(Exception, match=r"drift removal needs at least 2 whole output revolutions, the recording has 1"):
        analyze({k: v[: int(1.5 * 4500)] for k, v in a.items()}, drift=True)


def test_expected_orders_of_the_paper_drive():
    got = {e.order: e.label for e in expected_orders(D)}
    # 1 ring, i = 6 WG, Zb = 10 tooth space past the rods, Zk = 12, lcm(2,10) i = 60, lcm(4,10) i = 120
    assert sorted(got) == [1.0, 6.0, 10.0, 12.0, 60.0, 120.0]
    assert got[120.0] == "tooth handovers (20 per WG revolution)"  # = movable_teeth x waves per WG turn


def test_a_fractional_ratio_is_averaged_over_the_hunting_period():
    # Zk = 13, Zh = 2: i = 6.5, WG and ring meet again after 2 ring revolutions; the WG order 6.5 is then synchronous.
    d13 = Design(ring_teeth=13, waves=2)
    assert hunting_revolutions(d13) == 2
    rig = VirtualRig(duration_s=3.0, seed=6)
    r = analyze(simulate_arrays(order_te([(6.5, 0.01, 20.0), (13, 0.02, -40.0)], d13.signed_ratio), d13.signed_ratio, rig), d13)
    assert r.period_revs == 2 and r.angle_deg[-1] > 700
    assert r.amplitude_at(6.5) == pytest.approx(0.01, rel=0.02)  # 2 %: input encoder error / 6.5 at order 6.5
    assert r.amplitude_at(13) == pytest.approx(0.02, rel=0.01)
    with pytest.raises(ConfigError, match=r"order=6.25: not an order of this analysis \(multiples of 1/2"):
        r.amplitude_at(6.25)


def test_to_dict_has_the_fields_of_the_issue(paper_rig):
    d = paper_rig.to_dict()
    for key in ("te_peak_to_peak_deg", "te_rms_deg", "orders", "revolutions", "input_speed_rpm", "torque_Nm", "data"):
        assert key in d
    assert set(d["orders"][0]) >= {"order", "amplitude_deg", "phase_deg", "label"}
    assert d["input_speed_rpm"] == pytest.approx(1600.0, rel=1e-3)  # 0.2 % ripple averages out over whole turns
    assert d["torque_Nm"]["mean"] == pytest.approx(20.0, abs=0.02)  # 20 N m (Wei 2020) +- 5 sigma/sqrt(n)


def test_the_virtual_rig_is_deterministic_and_independent_of_chunking():
    te = order_te(ORDERS, D.signed_ratio)
    rig = VirtualRig(duration_s=0.2, seed=9)
    whole = simulate_arrays(te, D.signed_ratio, rig)
    again = simulate_arrays(te, D.signed_ratio, rig)
    import pyarrow as pa

    chunked = pa.concat_tables(list(simulate(te, D.signed_ratio, rig, chunk_rows=777)))
    for name in whole:
        np.testing.assert_array_equal(whole[name], again[name])
        np.testing.assert_array_equal(whole[name], chunked.column(name).to_numpy())
    other = simulate_arrays(te, D.signed_ratio, VirtualRig(duration_s=0.2, seed=10))
    assert not np.array_equal(other["output_deg"], whole["output_deg"])  # the seed matters


def test_encoder_error_stays_within_the_rated_accuracy():
    # With no TE, no noise and fine counts, what the rig reports at order >= 1 is the encoders' own error:
    # it must stay within the rated +-10" (output) + +-2"/6 (input at the ring), Wei 2020 sect. 6.
    fine_in = EncoderModel(noise_arcsec=0.0, counts_per_line=10000)
    fine_out = EncoderModel(noise_arcsec=0.0, counts_per_line=10000, accuracy_arcsec=10.0)
    rig = VirtualRig(duration_s=1.0, seed=12, input_encoder=fine_in, output_encoder=fine_out)
    r = analyze(simulate_arrays(lambda phi: np.zeros_like(phi), D.signed_ratio, rig))
    half_pp = r.te_peak_to_peak_deg * 3600 / 2
    assert 5.0 < half_pp <= 10.0 + 2.0 / 6 + 0.05  # near the rating (a random harmonic mix reaches > 50 %) and never above
