"""``swingdrive rig ...`` end to end: simulate -> analyze -> compare -> identify, outputs and user errors.

The CLI only parses, calls and prints; these tests check that the chain works from files, that the JSON
has the issue's fields, that figures and CSV are written, and that a user mistake is one line on stderr
with a non-zero exit code, never a traceback, and never touches the input file.
"""

import hashlib
import json

import pytest

from swingdrive.cli.main import main

CONFIG = """
[errors]
rod_length = [0.004, -0.003, 0.002, -0.001, -0.002, 0.001, -0.004, 0.003, 0.0, 0.002]
ring_profile = {form = 0.004, radial = [0.004, 0.0, -0.003, 0.002, 0.001, -0.002, 0.003, -0.001, 0.0, 0.002, -0.004, 0.001]}

[rig]
seed = 5
sample_rate_hz = 10000
"""


def sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("rigcli")
    cfg = d / "drive.toml"
    cfg.write_text(CONFIG)
    rec = d / "rec.parquet"
    assert main(["rig", "simulate", str(cfg), "--out", str(rec), "--duration-s", "1.0"]) == 0
    return cfg, rec


def run_json(capsys, argv):
    capsys.readouterr()
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_simulate_known_orders_then_analyze_json(tmp_path, capsys):
    rec = tmp_path / "orders.csv"
    assert main(["rig", "simulate", "--orders", "12:40:30,60:10", "--out", str(rec), "--duration-s", "1",
                 "--sample-rate-hz", "10000", "--seed", "3"]) == 0
    before = sha(rec)
    d = run_json(capsys, ["rig", "analyze", str(rec), "--json", "--quiet"])
    assert sha(rec) == before  # analyze only reads
    amp = {o["order"]: o["amplitude_arcsec"] for o in d["orders"]}
    # 40" and 10" injected: recovered within 2 % (input encoder +-2"/6 and noise are the residue)
    assert amp[12] == pytest.approx(40.0, rel=0.02) and amp[60] == pytest.approx(10.0, rel=0.02)
    phase = {o["order"]: o["phase_deg"] for o in d["orders"]}
    assert abs(phase[12] - 30.0) < 1.0
    assert {"te_peak_to_peak_deg", "te_rms_deg", "orders", "data", "revolutions"} <= set(d)


def test_analyze_text_plot_and_csv(files, tmp_path, capsys):
    cfg, rec = files
    png, csv = tmp_path / "a.png", tmp_path / "sync.csv"
    capsys.readouterr()
    assert main(["rig", "analyze", str(rec), "--config", str(cfg), "--plot", str(png), "--csv", str(csv), "-q"]) == 0
    out = capsys.readouterr().out
    assert "TE of the synchronous average: peak-to-peak" in out and "tooth handovers (20 per WG revolution)" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 30_000  # a real 3-panel figure
    rows = csv.read_text().splitlines()
    assert rows[0] == "ring_angle_deg,te_deg,te_arcsec,revolutions" and len(rows) == 1 + 2048  # 2250 samples/rev -> 2048 bins


def test_compare_reports_the_paper_criterion(files, tmp_path, capsys):
    cfg, rec = files
    d = run_json(capsys, ["rig", "compare", str(rec), "--config", str(cfg), "--json", "-q", "--plot", str(tmp_path / "c.png")])
    # same drive as simulated: what differs is the +-10" output encoder, a quantisation error of std
    # 10"/sqrt(3) = 5.8" at most (less after the synchronous average). The elastic loaded TE of these
    # errors is 33" peak-to-peak (teeth with clearance unload, MODEL.md sect. 9), so the correlation
    # of a perfect model is bounded by the noise: measured 0.87
    assert d["paper_criterion_met"] and d["rms_diff_arcsec"] < 10.0 / 3**0.5 and d["correlation"] > 0.8
    assert (tmp_path / "c.png").stat().st_size > 20_000
    capsys.readouterr()
    assert main(["rig", "compare", str(rec), "--config", str(cfg), "-q"]) == 0
    assert "Wei 2020, sect. 6 criterion (max difference 0.02 deg): met" in capsys.readouterr().out


def test_identify_json_and_text(files, capsys):
    cfg, rec = files
    d = run_json(capsys, ["rig", "identify", str(rec), "--config", str(cfg), "--json", "-q", "--groups", "rod_length,ring_profile"])
    by = {p["name"]: p for p in d["parameters"]}
    # ring radial pair 0+6: 0.004 + 0.003 mm injected; resolved and within 3 sigma. The recording is the
    # elastic loaded drive (MODEL.md sect. 9), nonlinear in errors this size (contacts open); the linear fit
    # takes what it cannot explain for noise, which lowers the resolution from ~1 (OT^2 model) to 0.89
    p = by["ring_radial[0]+ring_radial[6]"]
    assert p["resolution"] > 0.8 and abs(p["estimate_mm"] - 0.007) < 3 * p["sigma_mm"]
    capsys.readouterr()
    assert main(["rig", "identify", str(rec), "--config", str(cfg), "-q"]) == 0
    out = capsys.readouterr().out
    assert "no first-order influence on the TE (loaded teeth), not estimable: wg_ecc_x, wg_ecc_y, ring_ecc_x, ring_ecc_y" in out
    assert "not separable" in out


@pytest.mark.parametrize("argv, message, code", [
    (["rig", "analyze", "{missing}"], "no such file", 3),
    (["rig", "analyze", "{bad}"], "says CSV, but the file holds binary data", 3),
    (["rig", "simulate", "--orders", "12:x", "--out", "{out}"], "--orders='12:x': each item must be ORDER:AMPLITUDE_ARCSEC[:PHASE_DEG]", 2),
    (["rig", "simulate", "--orders", "12:40", "--out", "{out}", "--speed-rpm", "0"], "--speed-rpm=0: the rig must turn", 2),  # the option typed
    (["rig", "simulate", "--orders", "12:40", "--out", "{noext}"], "cannot tell the format from the name", 2),
    (["rig", "identify", "{rec}", "--config", "{cfg}", "--groups", "ring"], "groups: unknown error group 'ring'", 2),
])
def test_user_errors_are_one_line_on_stderr(files, tmp_path, capsys, argv, message, code):
    cfg, rec = files
    bad = tmp_path / "bad.csv"
    bad.write_bytes(bytes(range(256)))
    subs = {"missing": str(tmp_path / "none.csv"), "bad": str(bad), "out": str(tmp_path / "o.csv"),
            "noext": str(tmp_path / "o.dat"), "rec": str(rec), "cfg": str(cfg)}
    argv = [a.format(**subs) for a in argv]
    before = sha(bad)
    capsys.readouterr()
    assert main(argv) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("swingdrive: error: ") and message in err
    assert "Traceback" not in err
    assert sha(bad) == before


def test_rig_without_subcommand_prints_help(capsys):
    assert main(["rig"]) == 2
    assert "analyze" in capsys.readouterr().out


def test_unknown_rig_key_in_config_is_an_error(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[rig]\nsped_rpm = 1600\n")
    capsys.readouterr()
    assert main(["rig", "simulate", str(cfg), "--out", str(tmp_path / "o.parquet"), "--orders", "12:40"]) == 2
    assert "[rig]: unknown key 'sped_rpm' (did you mean 'speed_rpm'?)" in capsys.readouterr().err
