"""CLI behaviour of te, paper and verify: JSON shape, files, one-line errors."""

import json

import pytest

from swingdrive.cli.main import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_te_json_shape(capsys, tmp_path):
    cfg = tmp_path / "d.toml"
    cfg.write_text("[design]\n[errors]\nrod_length = 0.006\nwg_eccentricity = {magnitude = 0.006, phase_deg = 60}\n")
    code, out, err = run(capsys, "te", str(cfg), "--model", "exact", "--combine", "single", "--tooth", "3",
                         "--wg-angle", "10,20,0", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["model"] == "exact" and data["combine"] == "single"
    assert [p["wg_angle_deg"] for p in data["points"]] == [10.0, 20.0, 0.0]
    p = data["points"][0]
    assert set(p) == {"wg_angle_deg", "ring_angle_deg", "te_deg", "te_arcsec", "valid"}
    assert p["ring_angle_deg"] == pytest.approx(10.0 / 6.0)
    assert p["te_arcsec"] == pytest.approx(p["te_deg"] * 3600.0)
    # tooth 3 at phi = 0 has phase u = -2*alpha_3 = -216 deg, inside the return interval: valid
    assert data["points"][2]["valid"] is True


def test_te_default_covers_one_ring_revolution_and_writes_files(capsys, tmp_path):
    csv_path, png = tmp_path / "te.csv", tmp_path / "te.png"
    code, out, err = run(capsys, "te", "--step-deg", "2", "--csv", str(csv_path), "--plot", str(png))
    assert code == 0
    assert "peak-to-peak" in out
    assert len(csv_path.read_text().splitlines()) == 1 + 360 * 6 // 2
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize("argv, message", [
    (["te", "--model", "exakt"], "invalid choice: 'exakt'"),
    (["te", "--wg-angle", "1,x"], "--wg-angle='1,x': must be comma-separated numbers in degrees"),
    (["te", "--combine", "single", "--tooth", "10"], "tooth=10: must be an integer in [0, 9]"),
    (["te", "--step-deg", "0"], "--step-deg=0.0: must be a positive number of degrees"),  # the option typed, not the argument
    (["te", "nosuch.toml"], "config='nosuch.toml': no such file"),
    (["te", "--csv", "/nonexistent/dir/x.csv"], "the folder '/nonexistent/dir' does not exist"),
])
def test_user_mistakes_exit_non_zero_with_one_line(capsys, argv, message):
    code, out, err = run(capsys, *argv) if argv[1:2] != ["--model"] else (None, None, None)
    if code is None:  # argparse exits via SystemExit
        with pytest.raises(SystemExit) as exc:
            main(argv)
        code = exc.value.code
        out, err = capsys.readouterr()
    assert code != 0
    assert message in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


def test_paper_study_outputs(capsys, tmp_path):
    code, out, err = run(capsys, "paper", "--out", str(tmp_path / "p"), "--step-deg", "1", "--json")
    assert code == 0
    data = json.loads(out)
    facts = data["facts"]["exact"]
    # Wei 2020 sect. 5: WG / ring eccentric period ratio = i = 6, ring profile 12 per ring revolution,
    # combined repeats once per ring revolution
    assert facts["period_ratio_wg_vs_ring_eccentric"] == 6
    assert facts["ring_profile_repeats_per_ring_rev"] == 12
    assert facts["combined_repeats_per_ring_rev"] == 1
    assert len(list((tmp_path / "p").glob("fig6*.png"))) == 8
    assert (tmp_path / "p" / "summary.json").exists()


def test_verify_reports_slope_two(capsys):
    code, out, err = run(capsys, "verify", "--step-deg", "4", "--json")
    assert code == 0
    data = json.loads(out)
    for g, slope in data["linear_vs_exact_loglog_slope"].items():
        # over 1e-4..1e-1 mm the higher orders bend the fit up a little (measured 2.00-2.2)
        assert 1.9 < slope < 2.4, g


def test_undercut_design_warns_on_stderr_and_keeps_json_clean(capsys, tmp_path):
    cfg = tmp_path / "uc.toml"
    cfg.write_text("[design]\nswing_coefficient = 0.26\n")  # above the paper drive's undercut limit (~0.23 rad)
    code, out, err = run(capsys, "te", str(cfg), "--step-deg", "5", "--json")
    assert code == 0
    json.loads(out)  # stdout holds the JSON document only
    assert err.startswith("swingdrive: warning: ring profile undercut")


def test_a_drive_that_fails_a_design_rule_is_warned_about(capsys, tmp_path):
    # A = 0.001 rad: the ring profile is nearly a circle and the ring stage works at ~89.9 deg of pressure
    # angle, a mechanism that self-locks; its TE figures (millions of arcsec) must not come without a word
    cfg = tmp_path / "flat.toml"
    cfg.write_text("[design]\nswing_coefficient = 0.001\n")
    code, out, err = run(capsys, "te", str(cfg), "--step-deg", "10")
    assert code == 0
    assert "design rule failed, ring-stage pressure angle (forward)" in err and "self-locks" in err
    code, out, err = run(capsys, "te", "--step-deg", "10")  # the paper's drive passes every rule: no warning
    assert code == 0 and "design rule failed" not in err
