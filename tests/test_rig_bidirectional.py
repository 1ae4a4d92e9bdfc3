"""The bidirectional TE test against synthetic recordings of known deviation curves.

The deviation of each direction is a known function of the input angle (orders 1 and 12 of the output
revolution) shifted by -+ half a known lost motion; the transmission accuracy of a direction is then the
peak-to-peak of that function over a revolution (the largest positive plus the largest negative deviation
from the start, which sum to it), the lost motion in motion is the known shift, and identical runs repeat
to zero.
"""

import hashlib
import json

import numpy as np
import pytest

from swingdrive.cli.main import main
from swingdrive.design import PAPER_DESIGN
from swingdrive.rig.bidirectional import analyze_bidirectional
from swingdrive.rig.loops import BidirectionalTest, simulate_bidirectional
from swingdrive.rig.synth import write_recording

SI = PAPER_DESIGN.signed_ratio
I = abs(SI)
LM = 30.0  # [arcsec]


def base(phi):
    th = np.radians(np.asarray(phi) / I)
    return 20.0 * np.sin(th + 0.3) + 5.0 * np.sin(12 * th)  # [arcsec]


FWD = lambda p: base(p) - LM / 2  # noqa: E731  the output lags in either direction
BWD = lambda p: base(p) + LM / 2  # noqa: E731
GRID = np.linspace(0, 360 * I, 200001)
PP = float(base(GRID).max() - base(GRID).min())  # peak-to-peak over one output revolution [arcsec]


def test_noise_free_runs_give_accuracy_lost_motion_and_zero_repeatability():
    rec = simulate_bidirectional(FWD, BWD, SI, BidirectionalTest(runs=2, revolutions=1.1))
    r = analyze_bidirectional(rec, PAPER_DESIGN)
    # bin means of 0.1 deg smooth order 12 by 1 - (12 x 0.1 deg)^2 / 24 ~ 2e-5: far below 1e-3"
    assert r.accuracy_forward_arcsec == pytest.approx(PP, abs=2e-3)
    assert r.accuracy_backward_arcsec == pytest.approx(PP, abs=2e-3)
    assert r.forward_positive_arcsec + r.forward_negative_arcsec == pytest.approx(r.accuracy_forward_arcsec, rel=1e-12)
    # the two directions sample a 0.1 deg bin at different points: a bin mean may differ by up to the slope
    # (<= 1.4"/deg) x half a bin = 0.07"; over the revolution these differences average out
    assert r.lost_motion_in_motion_arcsec == pytest.approx(LM, abs=1e-3)
    assert r.difference_min_arcsec == pytest.approx(LM, abs=0.07) and r.difference_max_arcsec == pytest.approx(LM, abs=0.07)
    assert r.repeatability_arcsec == pytest.approx(0.0, abs=0.07)
    assert (r.runs_forward, r.runs_backward) == (2, 2)


def test_opposite_ring_rotation_gives_the_same_figures():
    # s = -1 (ring turning against the WG): the deviation is taken in the output's own sense
    rec = simulate_bidirectional(FWD, BWD, -SI, BidirectionalTest(runs=1))

    class Opp:
        signed_ratio = -SI

    r = analyze_bidirectional(rec, Opp())
    assert r.lost_motion_in_motion_arcsec == pytest.approx(LM, abs=1e-3)  # as above
    assert r.transmission_accuracy_arcsec == pytest.approx(PP, abs=2e-3)
    assert r.repeatability_arcsec is None


def test_repeatability_is_the_shift_between_runs():
    test = BidirectionalTest(runs=2, revolutions=1.1, dwell_s=0.5)
    rec = simulate_bidirectional(FWD, BWD, SI, test)
    run_s = 360 * I * test.revolutions / (6 * test.output_rpm * I)
    after = rec["time_s"] > 2 * run_s + 1.5 * test.dwell_s  # in the dwell after the first backward run
    rec["output_deg"] = rec["output_deg"] + np.where(after, 4.0 / 3600.0, 0.0)  # a 4" settling between runs
    r = analyze_bidirectional(rec, PAPER_DESIGN)
    assert r.repeatability_arcsec == pytest.approx(4.0, abs=0.07)  # bin sampling, as above
    assert r.lost_motion_in_motion_arcsec == pytest.approx(LM, abs=1e-3)


def test_noisy_runs_within_the_noise():
    test = BidirectionalTest(runs=3, output_noise_arcsec=1.0, input_noise_arcsec=0.5, output_counts_per_rev=2**24, seed=2)
    r = analyze_bidirectional(simulate_bidirectional(FWD, BWD, SI, test), PAPER_DESIGN)
    samples_per_bin = test.sample_rate_hz * 60 / test.output_rpm / 3600  # 3.33
    sigma = np.hypot(1.0, 0.5 / I) / np.sqrt(samples_per_bin * test.runs)  # one bin of the mean of 3 runs [arcsec]
    # the extremes of 3600 noisy bins sit at most ~4 sigma off the curve's; the lost motion is a mean of 3600
    assert abs(r.transmission_accuracy_arcsec - PP) < 2 * 4 * sigma
    assert abs(r.lost_motion_in_motion_arcsec - LM) < 4 * np.sqrt(2) * sigma / np.sqrt(3600) * 3
    assert r.repeatability_arcsec < 2 * 4.5 * sigma * np.sqrt(test.runs)


def sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_cli_json_plot_and_bad_recordings(tmp_path, capsys):
    import pyarrow as pa

    rec = simulate_bidirectional(FWD, BWD, SI, BidirectionalTest(runs=2, output_noise_arcsec=0.5, seed=1))
    rec["input_deg"] = np.mod(rec["input_deg"], 360.0)  # absolute encoders: wrapped angles
    rec["output_deg"] = np.mod(rec["output_deg"], 360.0)
    path = write_recording(tmp_path / "bidi.parquet", [pa.table(rec)])
    before = sha(path)
    png = tmp_path / "bidi.png"
    assert main(["rig", "bidirectional", str(path), "--json", "--plot", str(png)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert {"transmission_accuracy_arcsec", "lost_motion_in_motion_arcsec", "repeatability_arcsec", "forward", "backward"} <= set(d)
    assert d["lost_motion_in_motion_arcsec"] == pytest.approx(LM, abs=0.1)
    assert png.stat().st_size > 10000 and sha(path) == before
    assert main(["rig", "bidirectional", str(path)]) == 0
    assert "transmission accuracy" in capsys.readouterr().out
    # one direction only; and a wrong ratio
    n = rec["time_s"].size // 5
    one = write_recording(tmp_path / "one.csv", [pa.table({k: v[:n] for k, v in rec.items()})])
    for p, argv, word in ((one, [], "reverse"), (path, ["--config", str(tmp_path / "c.toml")], "ratio")):
        (tmp_path / "c.toml").write_text("[design]\nring_teeth = 14\n")
        b = sha(p)
        code = main(["rig", "bidirectional", str(p), *argv])
        err = capsys.readouterr().err
        errors = [line for line in err.splitlines() if "error" in line]  # (a config may add an undercut warning)
        assert code == 2 and len(errors) == 1 and word in errors[0] and "Traceback" not in err, err
        assert sha(p) == b
