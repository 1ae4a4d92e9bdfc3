"""CLI commands design, kinematics, profile, draw: JSON on stdout, one-line errors, exit codes.

Behaviour tests: --json output parses and holds the documented fields with no NaN, the
physics in it is right (i_H i_K = i, null at dwell), and every user mistake exits non-zero with
exactly one line on stderr and no traceback.
"""

import json
import math
import re
import subprocess
import sys

import pytest

from swingdrive.cli.main import main


def _no_nan(text):
    def bad(name):
        raise AssertionError(f"JSON contains {name}")

    return json.loads(text, parse_constant=bad)


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_design_json_has_the_documented_fields(capsys):
    code, out, err = run(capsys, "design", "--json")
    assert code == 0 and err == ""
    data = _no_nan(out)
    assert data["ratio"] == 6.0 and data["movable_teeth"] == 10
    # closed form: at the base of the swing the pin sits on the base circle, |O O1| = r0 + r, so
    # cos(beta0) = (rc^2 + l^2 - (r0 + r)^2) / (2 rc l) (law of cosines in the triangle O O2 O1)
    assert data["beta0_deg"] == pytest.approx(math.degrees(math.acos((48**2 + 12**2 - 46**2) / (2 * 48 * 12))), abs=1e-9)
    assert data["ring_min_curvature_radius_mm"] == pytest.approx(7.98, abs=0.01)  # MODEL.md sect. 3
    assert data["wg_min_curvature_radius_mm"] > 6.0
    assert data["undercut"] is False
    assert 0.225 < data["undercut_limit_swing_coefficient_rad"] < 0.235
    for key in ("ring_teeth", "rod_length", "pitch_radius_mm", "ring_undercut_margin_mm", "ring_pressure_angle_deg", "warnings"):
        assert key in data


def test_design_table_is_readable(capsys):
    code, out, _ = run(capsys, "design")
    assert code == 0
    assert out.splitlines()[0].split() == ["quantity", "value"]
    assert any(line.split()[:2] == ["ratio", "6"] for line in out.splitlines())


def test_undercut_warns_and_strict_fails(tmp_path, capsys):
    cfg = tmp_path / "undercut.toml"
    cfg.write_text("[design]\nswing_coefficient = 0.25\n")
    code, out, err = run(capsys, "design", str(cfg), "--json")
    assert code == 0 and _no_nan(out)["ring_undercut"] is True
    assert err.startswith("swingdrive: warning: ring profile undercut")
    code, out, err = run(capsys, "design", str(cfg), "--strict")
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "ring profile undercut" in err and "--strict" in err


def test_kinematics_json_points(capsys):
    code, out, err = run(capsys, "kinematics", "--tooth", "3", "--wg-angle", "0,30,108,150", "--json")
    assert code == 0 and err == ""
    data = _no_nan(out)
    assert data["tooth"] == 3 and len(data["points"]) == 4
    p0, p30, p108, p150 = data["points"]
    # tooth 3 sits at alpha = 108 deg: phase u = Zh (phi - alpha) = 0 there, a dwell point
    assert p108["phase_deg"] == pytest.approx(0.0, abs=1e-9)
    assert p108["i_H"] is None and p108["i_K"] is None and p108["dwell"] is True
    for p in (p0, p30, p150):
        assert p["i_H"] * p["i_K"] == pytest.approx(6.0, rel=1e-9)  # Wei 2020, eqs (23)-(24)
        assert len(p["O1"]) == len(p["M"]) == len(p["N"]) == len(p["n_H"]) == len(p["n_K"]) == 2
    assert p150["interval"] == "lift" and p30["interval"] == "return"  # u = 84 deg, u = -156 deg = 204 deg
    assert p30["cycle_phase_deg"] == pytest.approx(204.0)


def test_kinematics_default_angles_and_table(capsys):
    code, out, _ = run(capsys, "kinematics")
    assert code == 0
    lines = out.splitlines()
    assert lines[1].split()[0] == "wg_deg" and len(lines) == 3 + 25  # title, header, rule, 0..360 by 15


@pytest.mark.parametrize(
    "argv, message",
    [
        (["kinematics", "--tooth", "10"], r"--tooth=10: must be in \[0, 9\] \(movable_teeth = 10\)"),
        (["kinematics", "--wg-angle", "a,b"], r"--wg-angle='a,b': must be comma-separated numbers in degrees"),
        (["design", "no_such.toml"], r"config='no_such.toml': no such file"),
        (["profile", "--out", "x.txt"], r"--out='x.txt': give --format csv\|dxf\|svg"),
        (["profile", "--out", "x.csv", "--chord-tol", "0"], r"--chord-tol='0': must be a positive number"),
        (["draw", "--out", "x.jpg"], r"--out='x.jpg': the extension must be .png or .svg"),
        (["draw", "--out", "x.png", "--wg-angle", "1,2"], r"--wg-angle='1,2': give one angle in degrees"),
    ],
)
def test_user_mistakes_exit_nonzero_with_one_line(capsys, tmp_path, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, *argv)
    assert code != 0 and out == ""
    assert len(err.strip().splitlines()) == 1
    assert re.search(message, err), err


@pytest.mark.parametrize(
    "toml, message",
    [
        ("[design]\nrod_lenght = 12\n", "unknown key 'rod_lenght'"),
        ("[design]\nroller_radius = 21.0\n", "roller_radius=21 mm, base_radius=40 mm, distribution_radius=48 mm, rod_length=12 mm: the roller would not fit"),
        ("[design\n", "not valid TOML"),
        ("[desgn]\n", "unknown key 'desgn'"),
    ],
)
def test_bad_config_is_one_line(capsys, tmp_path, toml, message):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(toml)
    code, out, err = run(capsys, "design", str(cfg), "--json")
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and message in err


def test_profile_writes_each_format(capsys, tmp_path):
    for fmt in ("csv", "dxf", "svg"):
        out_file = tmp_path / f"p.{fmt}"
        code, out, err = run(capsys, "profile", "--format", fmt, "--out", str(out_file), "--json")
        assert code == 0 and err == ""
        data = _no_nan(out)
        assert data["format"] == fmt and out_file.stat().st_size > 1000
        assert all(m["max_chord_deviation_mm"] <= 1e-3 for m in data["members"].values())
    code, out, _ = run(capsys, "profile", "--out", str(tmp_path / "w.dxf"), "--member", "wg", "--chord-tol", "0.01")
    assert code == 0 and out.startswith("wrote ") and "wg" in out and "ring" not in out.split("\n", 1)[1]


def test_profile_unwritable_path(capsys, tmp_path):
    code, out, err = run(capsys, "profile", "--out", str(tmp_path / "nodir" / "p.dxf"))
    assert code == 2 and "nodir' does not exist" in err and len(err.strip().splitlines()) == 1  # refused before any work


def test_draw_png_and_svg(capsys, tmp_path):
    code, out, err = run(capsys, "draw", "--wg-angle", "20", "--out", str(tmp_path / "d.png"))
    assert code == 0 and (tmp_path / "d.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code, out, err = run(capsys, "draw", "--profiles", "--out", str(tmp_path / "d.svg"), "--json")
    assert code == 0 and _no_nan(out)["what"] == "profiles"
    assert b"<svg" in (tmp_path / "d.svg").read_bytes()[:500]


def test_bad_choice_is_an_argparse_error_not_a_traceback():
    # Through the real entry point: argparse errors are one line, exit 2.
    proc = subprocess.run(
        [sys.executable, "-m", "swingdrive.cli.main", "profile", "--format", "pdf", "--out", "x.pdf"],
        capture_output=True, text=True,
    )
    assert proc.returncode == 2 and proc.stdout == ""
    assert len(proc.stderr.strip().splitlines()) == 1 and "invalid choice: 'pdf'" in proc.stderr
