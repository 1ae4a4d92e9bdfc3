"""Acceptance pass: user mistakes give one line on stderr that names the parameter, the value and the
rule, a non-zero exit code, no traceback, and leave the input files untouched; output holds no NaN.

Each case is a defect found in the acceptance pass (regression, not truth).
"""

from __future__ import annotations

import hashlib
import json
import math
import subprocess
import sys

import pytest

from swingdrive.cli.main import main
from swingdrive.config import errors_from_table, load_config, tolerances_from_table
from swingdrive.design import PAPER_DESIGN
from swingdrive.exceptions import ConfigError
from swingdrive.rig.synth import VirtualRig


def sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def one_line_error(capsys, argv, message, code=2):
    """Run the CLI; assert exit ``code``, nothing on stdout, one line on stderr containing ``message``."""
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse
        rc = exc.code
    out, err = capsys.readouterr()
    assert rc == code, (rc, err)
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("swingdrive: error: "), err
    assert "Traceback" not in err
    assert message in err, err
    return err


def no_nan_json(text):
    def reject(constant):
        raise AssertionError(f"{constant} in JSON output")

    return json.loads(text, parse_constant=reject)


# --- config files -----------------------------------------------------------------------------

@pytest.mark.parametrize("content", [b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", b"\xff\xfe[design]\n", bytes(range(256))])
def test_binary_config_is_one_line_and_untouched(tmp_path, capsys, content):
    cfg = tmp_path / "drive.toml"
    cfg.write_bytes(content)
    before = sha(cfg)
    one_line_error(capsys, ["design", str(cfg)], f"config='{cfg}': not a TOML text file (it is not UTF-8 text; binary data?)")
    assert sha(cfg) == before
    with pytest.raises(ConfigError, match=r"not a TOML text file"):
        load_config(cfg)


def test_directory_as_config(tmp_path, capsys):
    one_line_error(capsys, ["te", str(tmp_path)], f"config='{tmp_path}': is a directory, expected a TOML file")


@pytest.mark.parametrize("toml, message", [
    ("[errors]\nwg_ecentricity = { magnitude = 0.006 }\n", "[errors]: unknown key 'wg_ecentricity' (did you mean 'wg_eccentricity'?)"),
    ("[tolerances]\nwg_eccentricity = { tolerence = 0.006 }\n", "[tolerances].wg_eccentricity: unknown key 'tolerence' (did you mean 'tolerance'?)"),
    ("[tolerances]\nrod_length = { tolerance = nan }\n", "[tolerances].rod_length.tolerance=nan: must be finite"),
    ("[rig]\nspeed_rpm = inf\n", "[rig].speed_rpm=inf: must be finite"),
    ("[rig]\nsped_rpm = 1600\n", "[rig]: unknown key 'sped_rpm' (did you mean 'speed_rpm'?)"),
    ("[rig]\nseed = -1\n", "seed=-1: must be an integer >= 0"),
])
def test_every_section_is_checked_whichever_command_reads_the_file(tmp_path, capsys, toml, message):
    cfg = tmp_path / "drive.toml"
    cfg.write_text(toml)
    before = sha(cfg)
    for command in (["design"], ["kinematics"], ["draw", "--out", str(tmp_path / "d.png")]):
        one_line_error(capsys, command + [str(cfg)], message)
    assert sha(cfg) == before


def test_harmonics_must_be_a_list():
    with pytest.raises(ConfigError, match=r"^\[errors\]\.wg_profile\.harmonics=5: must be a list of tables$"):
        errors_from_table({"wg_profile": {"harmonics": 5}}, PAPER_DESIGN)
    with pytest.raises(ConfigError, match=r"^\[tolerances\]\.wg_profile\.harmonics=5: must be a list of tables$"):
        tolerances_from_table({"wg_profile": {"harmonics": 5}}, PAPER_DESIGN)


# --- options ----------------------------------------------------------------------------------

@pytest.mark.parametrize("argv, message", [
    (["te", "--combin", "loaded"], "unrecognized arguments: --combin"),  # no silent abbreviation
    (["te", "--wg-angle", "1e300"], "--wg-angle='1e300': each angle must lie within +-1e+07 deg"),
    (["kinematics", "--wg-angle", "0,1e300"], "--wg-angle='0,1e300': each angle must lie within +-1e+07 deg"),
    (["draw", "--out", "x.png", "--dpi", "0"], "argument --dpi: '0': must be an integer from 10 to 2400 [dots per inch]"),
    (["draw", "--out", "x.png", "--dpi", "100000"], "argument --dpi: '100000': must be an integer from 10 to 2400"),
    (["profile", "--out", "x.dxf", "--chord-tol", "1e-12"], "--chord-tol='1e-12': must lie in [1e-06, 1] mm"),
    (["tolerance", "--samples", "1e30"], "samples=1e+30: must be at most 1e+10 assemblies (split the run)"),
    (["verify", "--step-deg", "0"], "--step-deg=0.0: must be a positive number of degrees"),  # the option typed
    (["rig", "analyze", "rec.csv", "--top", "-1"], "argument --top: '-1': must be an integer from 0 to 1000"),
    (["rig", "analyze", "rec.csv", "--chunk-rows", "0"], "argument --chunk-rows: '0': must be an integer >= 1"),
    (["rig", "identify", "rec.csv", "--config", "c.toml", "--output-accuracy-arcsec", "nan"],
     "argument --output-accuracy-arcsec: 'nan': must be a number >= 0 [arcsec]"),
    (["rig", "identify", "rec.csv", "--config", "c.toml", "--input-accuracy-arcsec", "-1"],
     "argument --input-accuracy-arcsec: '-1': must be a number >= 0 [arcsec]"),
    (["rig", "simulate", "--out", "o.csv", "--orders", "12:40", "--seed", "-1"], "seed=-1: must be an integer >= 0"),
    (["rig", "simulate", "--out", "o.csv", "--orders", "12:40", "--torque-nm", "nan"], "torque_Nm=nan: must be a finite number"),
    (["rig", "simulate", "--out", "o.csv", "--orders", "12:40", "--duration-s", "1e9"],
     "--duration-s=1e+09 s at 20000 Hz gives 2e+13 samples; a recording holds at most 1e+09"),
])
def test_bad_options_are_one_line(tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.chdir(tmp_path)
    one_line_error(capsys, argv, message)
    assert not (tmp_path / "o.csv").exists()


def test_paper_bad_step_is_one_line_and_creates_nothing(tmp_path, capsys):
    out = tmp_path / "study"
    one_line_error(capsys, ["paper", "--out", str(out), "--step-deg", "0"], "--step-deg=0.0: must be a positive number of degrees")
    assert not out.exists()


def test_identify_empty_groups(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[design]\n")
    one_line_error(capsys, ["rig", "identify", str(tmp_path / "rec.csv"), "--config", str(cfg), "--groups", ","],
                   "--groups=',': give at least one error group, comma-separated (default: all)")


# --- output paths -----------------------------------------------------------------------------

@pytest.mark.parametrize("argv, message", [
    (["te", "--step-deg", "6", "--plot", "{d}/te.xyz"], "--plot='{d}/te.xyz': the file name must end in one of "),
    (["verify", "--plot", "{d}/v.xyz"], "--plot='{d}/v.xyz': the file name must end in one of "),
    (["tolerance", "--samples", "10", "--plot", "{d}/t.xyz"], "--plot='{d}/t.xyz': the file name must end in one of "),
    (["sensitivity", "--plot", "{d}/s.xyz"], "--plot='{d}/s.xyz': the file name must end in one of "),
    (["rig", "analyze", "{d}/rec.csv", "--plot", "{d}/a.xyz"], "--plot='{d}/a.xyz': the file name must end in one of "),
    (["rig", "analyze", "{d}/rec.csv", "--plot", "{d}/no/a.png"], "--plot='{d}/no/a.png': the folder '{d}/no' does not exist"),
    (["rig", "analyze", "{d}/rec.csv", "--csv", "{d}"], "--csv='{d}': is a directory, expected a file path"),
    (["rig", "simulate", "--orders", "12:40", "--out", "{d}/no/o.csv"], "--out='{d}/no/o.csv': the folder '{d}/no' does not exist"),
    (["te", "--step-deg", "6", "--csv", "/proc/x.csv"], "--csv='/proc/x.csv': cannot write the file"),
    (["paper", "--out", "/proc/study"], "--out='/proc/study': cannot create the folder"),
])
def test_output_paths_are_checked_first(tmp_path, capsys, argv, message):
    d = str(tmp_path)
    one_line_error(capsys, [a.format(d=d) for a in argv], message.format(d=d))
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_rig_simulate_dir_as_out(tmp_path, capsys):
    one_line_error(capsys, ["rig", "simulate", "--orders", "12:40", "--out", str(tmp_path)],
                   f"--out='{tmp_path}': is a directory, expected a file path")


# --- readable output --------------------------------------------------------------------------

def test_te_without_valid_points_prints_no_nan(capsys):
    assert main(["te", "--combine", "single", "--wg-angle", "0,180"]) == 0
    out = capsys.readouterr().out
    assert "nan" not in out.lower() and "arcsec (no valid point)" in out
    assert main(["te", "--combine", "single", "--wg-angle", "0", "--json"]) == 0
    assert no_nan_json(capsys.readouterr().out)["points"][0]["te_deg"] is None


def test_design_table_states_units(capsys):
    assert main(["design"]) == 0
    rows = {line.split()[0]: line.split()[1:] for line in capsys.readouterr().out.splitlines()[2:] if line.strip()}  # the checks table follows a blank line
    assert rows["distribution_radius"] == ["48", "mm"] and rows["swing_coefficient"] == ["0.18", "rad"]
    assert rows["beta0_deg"][-1] == "deg" and rows["wg_pressure_angle_deg"][-1] == "deg"
    assert rows["ring_teeth"] == ["12"] and rows["ratio"] == ["6"]


def test_closed_pipe_is_not_a_traceback():
    """``swingdrive te --json | head -1``: the reader leaves early; no traceback on stderr."""
    proc = subprocess.Popen([sys.executable, "-m", "swingdrive.cli.main", "te", "--step-deg", "1", "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.wait(timeout=60)
    assert "Traceback" not in err and "BrokenPipeError" not in err, err


# --- library ----------------------------------------------------------------------------------

def test_virtual_rig_rules():
    with pytest.raises(ConfigError, match=r"^seed=-1: must be an integer >= 0$"):
        VirtualRig(seed=-1)
    with pytest.raises(ConfigError, match=r"^torque_Nm=nan: must be a finite number$"):
        VirtualRig(torque_Nm=math.nan)
    with pytest.raises(ConfigError, match=r"a recording holds at most 1e\+09"):
        VirtualRig(duration_s=1e6, sample_rate_hz=1e4)
