"""The datasheet table (swingdrive.rig.datasheet_table) and ``swingdrive datasheet``.

Predicted figures must be those of the loaded-drive model (swingdrive.load.datasheet: the table only
carries them), measured figures those of the rig analyses, and the spec verdicts follow the limits.
"""

import hashlib
import json
from dataclasses import replace

import pyarrow as pa
import pytest

from swingdrive.cli.main import main
from swingdrive.config import load_config
from swingdrive.exceptions import ConfigError
from swingdrive.load import datasheet
from swingdrive.rig import datasheet_table
from swingdrive.rig.bidirectional import analyze_bidirectional
from swingdrive.rig.datasheet import parse_spec, predicted_bidirectional, predicted_k
from swingdrive.rig.hysteresis import analyze_hysteresis
from swingdrive.rig.loops import BidirectionalTest, LoopTest, write_loop
from swingdrive.rig.synth import write_recording
from swingdrive.rig.virtual_tests import (
    simulate_bidirectional_model,
    simulate_hysteresis_model,
)

CFG = load_config(None)
T_R = 150.0  # [N m]
TH = (30.0, 90.0)


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    d = tmp_path_factory.mktemp("ds")
    rec, _ = simulate_hysteresis_model(CFG.design, CFG.load, None, rated_torque_Nm=T_R,
                                       test=LoopTest(peak_torque_Nm=T_R, torque_noise_Nm=0.3, angle_noise_arcsec=1.0, seed=1))
    hyst = write_loop(d / "hyst.parquet", rec)
    rec, _ = simulate_bidirectional_model(CFG.design, CFG.load, None, test=BidirectionalTest(runs=2, output_noise_arcsec=0.5, seed=1))
    te = write_recording(d / "te.parquet", [pa.table(rec)])
    return d, hyst, te


def test_table_carries_the_model_and_the_measurements(recordings):
    _, hyst, te = recordings
    h = analyze_hysteresis(hyst, T_R, TH)
    b = analyze_bidirectional(te, CFG.design)
    spec = parse_spec({"lost_motion_arcmin": 1.0, "rigidity_Nm_per_arcmin": {"min": 60, "max": 200}, "ratio": 6})
    t = datasheet_table(CFG.design, CFG.load, None, hysteresis=h, bidirectional=b, spec=spec, rated_torque_Nm=T_R)
    ds = datasheet(CFG.design, replace(CFG.load, rated_torque=T_R), None)
    assert t.row("lost_motion_arcmin").predicted == pytest.approx(ds.lost_motion_arcmin, rel=1e-12)
    assert t.row("rigidity_Nm_per_arcmin").predicted == pytest.approx(ds.rigidity_Nm_per_arcmin, rel=1e-12)
    assert t.row("torque_capacity_Nm").predicted == pytest.approx(ds.torque_capacity_Nm, rel=1e-12)
    assert t.row("backlash_arcmin").predicted == ds.backlash_arcmin
    assert t.row("lost_motion_arcmin").measured == h.lost_motion_arcmin
    assert t.row("k2_Nm_per_arcmin").measured == h.k_Nm_per_arcmin[1]
    assert t.row("transmission_accuracy_arcsec").measured == b.transmission_accuracy_arcsec
    assert t.row("ratio").predicted == 6 and t.row("ratio").measured == pytest.approx(6, rel=1e-3)
    assert t.passed is True
    d = t.to_dict()
    assert {r["key"] for r in d["rows"]} >= {"ratio", "rated_torque_Nm", "torque_capacity_Nm", "transmission_accuracy_arcsec",
                                             "lost_motion_arcmin", "hysteresis_loss_arcmin", "rigidity_Nm_per_arcmin",
                                             "k1_Nm_per_arcmin", "backlash_arcmin"}
    # a limit below the figure fails it, in both columns
    t = datasheet_table(CFG.design, CFG.load, None, hysteresis=h, spec=parse_spec({"lost_motion_arcmin": 0.01}), rated_torque_Nm=T_R)
    r = t.row("lost_motion_arcmin")
    assert r.predicted_pass is False and r.measured_pass is False and t.passed is False


def test_predicted_k3_from_half_the_rated_torque_is_the_rigidity():
    # at one WG position, K3 over T2 = 50 % T_R .. T_R is the rigidity's secant (identity, round-off)
    load = replace(CFG.load, rated_torque=T_R)
    phi = [0.3]
    k = predicted_k(CFG.design, load, None, "exact", T_R, (30.0, 75.0), wg_angle=phi)
    assert k[2] == pytest.approx(datasheet(CFG.design, load, None, wg_angle=phi).rigidity_Nm_per_arcmin, rel=1e-9)
    assert k[0] < k[1] < k[2]  # Hertz contacts stiffen with load


def test_predicted_bidirectional_without_load_has_no_lost_motion():
    # error-free drive: zero TE, and at zero running load nothing winds up either way
    p = predicted_bidirectional(CFG.design, CFG.load, None, torque=0.0, step_deg=2.0)
    assert p["lost_motion_in_motion_arcsec"] == pytest.approx(0.0, abs=1e-9)
    assert p["transmission_accuracy_arcsec"] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("table, match", [
    ({"lost_motion": 1.0}, "unknown key 'lost_motion'"),
    ({"lost_motion_arcmin": -1.0}, "lost_motion_arcmin=-1.0"),
    ({"rigidity_Nm_per_arcmin": {"min": 90, "max": 80}}, "min=90 is above max=80"),
    ({"rigidity_Nm_per_arcmin": {"typ": 90}}, "min and/or max"),
])
def test_bad_spec_names_the_key(table, match):
    with pytest.raises(ConfigError, match=match):
        parse_spec(table)


def sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_cli_html_pdf_json(recordings, capsys):
    d, hyst, te = recordings
    spec = d / "spec.toml"
    spec.write_text("[spec]\nlost_motion_arcmin = 1.0\nrigidity_Nm_per_arcmin = 60\n")
    before = sha(hyst), sha(te)
    out = d / "sheet.html"
    assert main(["datasheet", "--hysteresis", str(hyst), "--rated-torque", str(T_R), "--thresholds", "30,90",
                 "--recording", str(te), "--spec", str(spec), "--out", str(out), "--pdf", "--json"]) == 0
    j = json.loads(capsys.readouterr().out)
    assert j["passed"] is True and j["pdf_pages"] >= 3  # the table, the curve, the loop, the TE test
    rows = {r["key"]: r for r in j["rows"]}
    assert rows["lost_motion_arcmin"]["measured_pass"] is True and rows["k3_Nm_per_arcmin"]["predicted"] > 0
    text = out.read_text()
    assert "Drive datasheet" in text and "data:image/png;base64," in text
    assert (d / "sheet.pdf").read_bytes()[:5] == b"%PDF-"
    assert (sha(hyst), sha(te)) == before
    assert main(["datasheet", "--hysteresis", str(hyst), "--rated-torque", str(T_R), "--measured-only", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "lost motion" in printed and "wrote" in printed


def test_cli_bad_input_one_line_exit_2(tmp_path, capsys):
    out = tmp_path / "x.html"
    notorque = write_loop(tmp_path / "nt.csv", {"time_s": [0.0, 1.0, 2.0], "output_deg": [0.0, 0.1, 0.2]})
    bad_spec = tmp_path / "bad.toml"
    bad_spec.write_text("lost_motoin_arcmin = 1\n")
    for argv, word in (
        (["--hysteresis", str(notorque), "--rated-torque", "100"], "torque"),
        (["--spec", str(bad_spec)], "lost_motoin_arcmin"),
        (["--out", str(tmp_path / "x.txt")], "--out"),
    ):
        b = sha(notorque)
        code = main(["datasheet", "--out", str(out), *argv])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and word in err and "Traceback" not in err, err
        assert sha(notorque) == b


def test_one_way_recording_gives_the_transmission_accuracy(tmp_path, capsys):
    # a steady one-way rig recording (rig simulate): the synchronous average's peak-to-peak, no lost motion in motion
    rec = tmp_path / "oneway.parquet"
    assert main(["rig", "simulate", "--orders", "12:20:0", "--out", str(rec), "--duration-s", "1", "--sample-rate-hz", "10000",
                 "--seed", "2"]) == 0
    capsys.readouterr()
    assert main(["datasheet", "--recording", str(rec), "--measured-only", "--out", str(tmp_path / "s.html"), "--json"]) == 0
    rows = {r["key"]: r for r in json.loads(capsys.readouterr().out)["rows"]}
    # 20" at order 12 (p-p 40") plus the +-10" output and +-2"/6 input encoders of the virtual rig
    assert 40.0 - 1.0 < rows["transmission_accuracy_arcsec"]["measured"] < 40.0 + 2 * (10.0 + 2.0 / 6)
    assert "lost_motion_in_motion_arcsec" not in rows


def test_an_input_is_never_overwritten(recordings, capsys):
    d, hyst, te = recordings
    as_pdf = hyst.with_suffix(".pdf")  # recordings whose names end like the outputs to be written
    as_pdf.write_bytes(hyst.read_bytes())
    te_html = te.with_suffix(".html")
    te_html.write_bytes(te.read_bytes())
    before = sha(as_pdf), sha(te_html)
    for argv in (["datasheet", "--hysteresis", str(as_pdf), "--rated-torque", "150", "--out", str(hyst.with_suffix(".html")), "--pdf"],
                 ["datasheet", "--recording", str(te_html), "--out", str(te_html)],
                 ["rig", "hysteresis", str(as_pdf), "--rated-torque", "150", "--plot", str(as_pdf)],
                 ["rig", "bidirectional", str(te), "--plot", str(as_pdf), "--config", str(as_pdf)]):
        code = main(argv)
        err = capsys.readouterr().err
        # refused before any work, by the command itself or by the CLI's output guard (cli/guard.py)
        assert code == 2 and ("same file" in err or "is an input of this command" in err), (argv, err)
    assert (sha(as_pdf), sha(te_html)) == before
