"""The hysteresis test (MODEL.md sect. 9 definitions) against loops of known piecewise-linear curves.

The oracle is independent of the analysis: a Coulomb friction ``T_f`` is a play operator on the torque, so
away from a turning point the loading branch is ``curve(T - T_f)`` and the unloading branch
``curve(T + T_f)``, and after a turning point at ``T_p`` the branch sticks at ``curve(T_p - T_f)`` for
``2 T_f``. The figures are the sect. 9 definitions applied to these closed-form branches; for
``T_f + 3 % T_R < T1`` they reduce to lost motion ``0.06 T_R / K1 + b`` and hysteresis loss
``2 T_f / K1 + b``.
"""

import hashlib
import json
import math

import numpy as np
import pytest

from swingdrive.cli.main import main
from swingdrive.rig.hysteresis import WINDOW_FRACTION, analyze_hysteresis
from swingdrive.rig.loops import LoopTest, piecewise_curve, simulate_loop, write_loop
from swingdrive.rig.sources import ReadOptions

K = (2.0, 3.0, 4.0)  # [N m/arcmin]
TH = (20.0, 60.0)  # [N m]
T_R = 100.0  # [N m]
B = 0.5  # backlash [arcmin]
TF = 1.0  # friction [N m]
CURVE = piecewise_curve(K, TH, B)
SAMPLE_RATE = 499.7  # [Hz]: the zero crossings (at whole seconds) fall between samples: none at T = 0 exactly (where the
# backlash jump leaves the angle undefined: mid-gap)


def recorded(rec):
    return {k: v for k, v in rec.items() if not k.startswith("true_")}


def truth(peak=T_R, tf=TF, curve=CURVE, thresholds=TH):
    """Sect. 9 figures of the closed-form branches (see the module docstring)."""
    up = lambda T: float(curve(max(T - tf, -peak + tf)))  # noqa: E731  loading; sticks after the -peak turn
    down = lambda T: float(curve(min(T + tf, peak - tf)))  # noqa: E731  unloading; sticks after the +peak turn
    mid = lambda T: 0.5 * (up(T) + down(T))  # noqa: E731
    top = min(peak, T_R)
    out = {
        "lost_motion": mid(0.03 * T_R) - mid(-0.03 * T_R),
        "hysteresis_loss": down(0.0) - up(0.0),
        "rigidity": 0.5 * ((top - 0.5 * T_R) / (mid(top) - mid(0.5 * T_R)) + (top - 0.5 * T_R) / (mid(-0.5 * T_R) - mid(-top))),
    }
    if thresholds:
        b = [0.0, thresholds[0], thresholds[1], top]
        out["k"] = [0.5 * ((hi - lo) / (mid(hi) - mid(lo)) + (hi - lo) / (mid(-lo) - mid(-hi))) for lo, hi in zip(b[:-1], b[1:])]
    return out


def test_closed_forms_of_the_oracle():
    t = truth()
    # conditions of the closed forms: T_f + 3 % T_R = 4 N m < T1 = 20 N m
    assert t["lost_motion"] == pytest.approx(0.06 * T_R / K[0] + B, rel=1e-12)
    assert t["hysteresis_loss"] == pytest.approx(2 * TF / K[0] + B, rel=1e-12)


def test_noise_free_loop_gives_its_figures_exactly():
    rec = simulate_loop(CURVE, LoopTest(peak_torque_Nm=T_R, friction_Nm=TF, dwell_s=1.0, sample_rate_hz=SAMPLE_RATE))
    r = analyze_hysteresis(recorded(rec), T_R, TH)
    t = truth()
    # every reading window lies on one straight piece of the curve (or in the stick at a tip), where the
    # two-point reading is exact: round-off only
    assert r.lost_motion_arcmin == pytest.approx(t["lost_motion"], rel=1e-9)
    assert r.hysteresis_loss_arcmin == pytest.approx(t["hysteresis_loss"], rel=1e-9)
    assert r.rigidity_Nm_per_arcmin == pytest.approx(t["rigidity"], rel=1e-9)
    assert r.k_Nm_per_arcmin == pytest.approx(t["k"], rel=1e-9)
    assert r.cycles_used == 3 and r.repeatability_arcmin == pytest.approx(0.0, abs=1e-9)
    assert r.rigidity_halves_Nm_per_arcmin[0] == pytest.approx(r.rigidity_halves_Nm_per_arcmin[1], rel=1e-9)  # odd curve


def test_without_friction_the_loop_is_the_backlash():
    # MODEL.md sect. 9: "Without friction the curve has no hysteresis beyond the backlash"
    rec = simulate_loop(CURVE, LoopTest(peak_torque_Nm=T_R, friction_Nm=0.0, sample_rate_hz=SAMPLE_RATE))
    r = analyze_hysteresis(recorded(rec), T_R, TH)
    assert r.hysteresis_loss_arcmin == pytest.approx(B, rel=1e-9)
    assert r.lost_motion_arcmin == pytest.approx(0.06 * T_R / K[0] + B, rel=1e-9)
    assert r.rigidity_Nm_per_arcmin == pytest.approx(truth(tf=0.0)["rigidity"], rel=1e-9)


def reading_sigma(test: LoopTest, slope_arcmin_per_Nm: float) -> float:
    """1-sigma of one branch reading averaged over the cycles [arcmin].

    A window of ``w`` N m holds ``n = w / (torque step per sample)`` samples; its mean angle carries the
    angle noise and, through the slope, the torque noise: ``sqrt(s_a^2 + (slope s_T)^2 / n)``. The reading
    extrapolates from window centres at ``w/2`` and ``3w/2``: weights 1.5 and -0.5, a factor sqrt(2.5).
    """
    w = WINDOW_FRACTION * T_R
    n = w / (2 * test.peak_torque_Nm / (test.ramp_s * test.sample_rate_hz))
    s = math.hypot(test.angle_noise_arcsec / 60.0, slope_arcmin_per_Nm * test.torque_noise_Nm)
    return s / math.sqrt(n) * math.sqrt(2.5) / math.sqrt(test.cycles)


@pytest.mark.parametrize("seed, dwell_s", [(1, 0.0), (2, 5.0)])
def test_noisy_loop_gives_its_figures_within_the_noise(seed, dwell_s):
    test = LoopTest(peak_torque_Nm=T_R, friction_Nm=TF, torque_noise_Nm=0.3, angle_noise_arcsec=1.0, dwell_s=dwell_s,
                    counts_per_rev=2**23, angle_offset_deg=123.4, seed=seed)
    r = analyze_hysteresis(recorded(simulate_loop(CURVE, test)), T_R, TH)
    t = truth()
    s0 = reading_sigma(test, 1 / K[0])  # near zero torque the slope is 1/K1
    # lost motion: (u+ + d+ - u- - d-)/2 -> sigma s0; hysteresis loss d0 - u0 -> sqrt(2) s0; 4 sigma bounds
    # (plus 0.2" of the 2**23-count quantisation, 0.15" per count, negligible)
    assert abs(r.lost_motion_arcmin - t["lost_motion"]) < 4 * s0
    assert abs(r.hysteresis_loss_arcmin - t["hysteresis_loss"]) < 4 * math.sqrt(2) * s0
    s3 = reading_sigma(test, 1 / K[2])
    # rigidity: the angle span of the two halves is 2 x ~12 arcmin, read from 8 readings of sigma s3
    span = 2 * T_R * 0.5 / t["rigidity"]
    assert abs(r.rigidity_Nm_per_arcmin / t["rigidity"] - 1) < 4 * math.sqrt(8) * 0.5 * s3 / span
    assert r.repeatability_arcmin < 10 * s0 * math.sqrt(test.cycles)  # a spread of 3 noisy readings


def test_reversed_angle_sense_is_read_with_a_note():
    rec = recorded(simulate_loop(CURVE, LoopTest(peak_torque_Nm=T_R, friction_Nm=TF, sample_rate_hz=SAMPLE_RATE)))
    rec["output_deg"] = -rec["output_deg"]
    r = analyze_hysteresis(rec, T_R, TH)
    assert r.angle_sign == -1 and any("sign reversed" in n for n in r.notes)
    assert r.lost_motion_arcmin == pytest.approx(truth()["lost_motion"], rel=1e-9)


def test_peak_below_rated_torque_reads_the_secant_to_the_peak():
    peak = 90.0
    rec = simulate_loop(CURVE, LoopTest(peak_torque_Nm=peak, friction_Nm=TF, sample_rate_hz=SAMPLE_RATE))
    r = analyze_hysteresis(recorded(rec), T_R)
    assert r.rigidity_range_Nm[1] == pytest.approx(peak, rel=1e-3)  # the smoothed turning point
    assert any("rigidity secant" in n for n in r.notes)
    # the secant to the smoothed turning point: within 0.2 % of the one to the true peak (a 1 % T_R smoothing
    # rounds the tip off by ~0.25 % T_R of torque on a slope of 1/K3)
    assert r.rigidity_Nm_per_arcmin == pytest.approx(truth(peak=peak)["rigidity"], rel=2e-3)


def test_files_chunked_equal_in_memory(tmp_path):
    rec = simulate_loop(CURVE, LoopTest(peak_torque_Nm=T_R, friction_Nm=TF, torque_noise_Nm=0.2, angle_noise_arcsec=1.0,
                                        angle_offset_deg=359.95, seed=4))
    rec["output_deg"] = np.mod(rec["output_deg"], 360.0)  # an absolute encoder wrapping through 0
    mem = analyze_hysteresis(recorded(rec), T_R, TH)
    for name in ("loop.parquet", "loop.csv"):
        path = write_loop(tmp_path / name, rec)
        r = analyze_hysteresis(path, T_R, TH, ReadOptions(chunk_rows=1000))
        # same samples (the CSV keeps 17 significant digits): the same figures to round-off
        assert r.lost_motion_arcmin == pytest.approx(mem.lost_motion_arcmin, rel=1e-9)
        assert r.rigidity_Nm_per_arcmin == pytest.approx(mem.rigidity_Nm_per_arcmin, rel=1e-9)
        assert any("unwrapped" in x for x in r.repairs)


# --- CLI -------------------------------------------------------------------------------------------
def sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def loop_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("hyst")
    rec = simulate_loop(CURVE, LoopTest(peak_torque_Nm=T_R, friction_Nm=TF, torque_noise_Nm=0.2, angle_noise_arcsec=1.0, seed=3))
    return write_loop(d / "loop.csv", rec), rec


def test_cli_json_table_and_plot(loop_file, tmp_path, capsys):
    path, _ = loop_file
    before = sha(path)
    png = tmp_path / "loop.png"
    assert main(["rig", "hysteresis", str(path), "--rated-torque", "100", "--thresholds", "20,60", "--json",
                 "--plot", str(png)]) == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("lost_motion_arcmin", "hysteresis_loss_arcmin", "rigidity_Nm_per_arcmin", "k1_Nm_per_arcmin",
                "k2_Nm_per_arcmin", "k3_Nm_per_arcmin", "repeatability_arcmin", "cycles_used"):
        assert key in d, key
    assert d["cycles_used"] == 3
    assert png.stat().st_size > 10000 and sha(path) == before
    assert main(["rig", "hysteresis", str(path), "--rated-torque", "100"]) == 0
    out = capsys.readouterr().out
    assert "lost motion" in out and "arcmin" in out and "K1" not in out


def bad_cli(capsys, path, *extra):
    before = sha(path)
    capsys.readouterr()
    code = main(["rig", "hysteresis", str(path), "--rated-torque", "100", *extra])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert sha(path) == before
    return err


def test_bad_recordings_one_line_exit_2_file_untouched(loop_file, tmp_path, capsys):
    _, rec = loop_file
    cols = recorded(rec)
    # no torque column
    p = write_loop(tmp_path / "notorque.csv", {k: v for k, v in cols.items() if k != "torque_Nm"})
    assert "torque" in bad_cli(capsys, p)
    # torque never reaching 50 % T_R: the rated torque given is 10 x too large
    p = write_loop(tmp_path / "low.csv", {**cols, "torque_Nm": cols["torque_Nm"] / 10.0})
    assert "50 %" in bad_cli(capsys, p)
    # one branch only: 0 -> +T_R -> -T_R -> 0 has two turning points, one unloading branch between them
    test = LoopTest(peak_torque_Nm=T_R, cycles=1, friction_Nm=TF, sample_rate_hz=SAMPLE_RATE)
    one = recorded(simulate_loop(CURVE, test))
    stop = int((test.ramp_s * 1.5 + 2 * test.dwell_s + test.ramp_s / 2) * SAMPLE_RATE)  # back at 0 after -T_R
    p = write_loop(tmp_path / "one.csv", {k: v[:stop] for k, v in one.items()})
    assert "branch" in bad_cli(capsys, p)
    # time running backwards
    t = cols["time_s"].copy()
    t[5000], t[5001] = t[5001], t[5000]
    p = write_loop(tmp_path / "back.csv", {**cols, "time_s": t})
    err = bad_cli(capsys, p)
    assert "time runs backwards at data row 5002" in err
    # thresholds out of order name the option
    path, _ = loop_file
    assert "--thresholds" in bad_cli(capsys, path, "--thresholds", "60,20")


def test_encoder_counts_with_a_counter_overflow(tmp_path):
    # an incremental encoder of 2**20 counts/rev on a 16-bit counter that overflows while the shaft twists
    # through its zero: the counts are unwrapped modulo 2**16 and converted to degrees
    from swingdrive.rig.sources import Encoder

    cpr = 2**20
    rec = simulate_loop(CURVE, LoopTest(peak_torque_Nm=T_R, friction_Nm=TF, sample_rate_hz=SAMPLE_RATE, counts_per_rev=cpr))
    counts = np.round(rec["output_deg"] * cpr / 360.0)
    cols = {"time_s": rec["time_s"], "output_counts": np.mod(counts, 2**16).astype(np.int64), "torque_Nm": rec["torque_Nm"]}
    path = write_loop(tmp_path / "counts.parquet", cols)
    r = analyze_hysteresis(path, T_R, TH, ReadOptions(output_encoder=Encoder(lines=cpr, counter_bits=16)))
    # quantised to 360 deg / 2**20 = 1.24" = 0.021': the figures within a count of the closed forms
    assert r.lost_motion_arcmin == pytest.approx(truth()["lost_motion"], abs=0.021)
    assert r.rigidity_Nm_per_arcmin == pytest.approx(truth()["rigidity"], rel=0.01)


def test_cli_simulate_test_round_trip(tmp_path, capsys):
    out = tmp_path / "v.parquet"
    assert main(["rig", "simulate-test", "hysteresis", "--out", str(out), "--rated-torque", "150", "--json"]) == 0
    model = json.loads(capsys.readouterr().out)["model_figures"]
    assert main(["rig", "hysteresis", str(out), "--rated-torque", "150", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    # noise-free and frictionless: as tests/test_rig_virtual_tests.py
    assert d["lost_motion_arcmin"] == pytest.approx(model["lost_motion_arcmin"], rel=1e-3)
    assert d["rigidity_Nm_per_arcmin"] == pytest.approx(model["rigidity_Nm_per_arcmin"], rel=1e-4)


def test_torque_spikes_are_removed_and_counted():
    test = LoopTest(peak_torque_Nm=T_R, friction_Nm=TF, torque_noise_Nm=0.3, angle_noise_arcsec=1.0, seed=5)
    rec = recorded(simulate_loop(CURVE, test))
    clean = analyze_hysteresis(rec, T_R, TH)
    rng = np.random.default_rng(0)
    at = rng.choice(rec["torque_Nm"].size, 25, replace=False)
    spiky = {**rec, "torque_Nm": rec["torque_Nm"].copy()}
    spiky["torque_Nm"][at] += rng.choice([-1.0, 1.0], at.size) * 1.5 * T_R  # glitches of 150 % T_R
    r = analyze_hysteresis(spiky, T_R, TH)
    assert any("removed 25 torque spike" in n for n in r.notes)
    # 25 of 73 501 samples gone: the windows lose at most a sample each, the figures move by far less than
    # the noise (one reading's sigma is ~0.03')
    assert r.lost_motion_arcmin == pytest.approx(clean.lost_motion_arcmin, abs=0.01)
    assert r.rigidity_Nm_per_arcmin == pytest.approx(clean.rigidity_Nm_per_arcmin, rel=2e-3)
    assert r.cycles_used == clean.cycles_used == 3
