"""Reliability and security at the edges (issue 14): files, sizes, the CLI's outputs, the rig reader.

One regression test per class of failure found by a hostile or careless user, plus properties
(hypothesis) that look for the rest of each class: no input file is ever overwritten, no traceback,
no hang, every message names the option and cuts what it echoes. The web app's share is in
``test_web_security.py``; the bounded load test in ``test_web_load.py``.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swingdrive.cli.common import to_jsonable
from swingdrive.cli.main import main
from swingdrive.config import load_config, loads_config
from swingdrive.design import MAX_TEETH, Design
from swingdrive.exceptions import MESSAGE_CHARS, ConfigError, DesignError, SwingdriveError, cut_message
from swingdrive.io.safe_write import check_output, same_file

SRC = str(Path(__file__).resolve().parents[1] / "src")


def sha(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def run(capsys, *argv):
    capsys.readouterr()
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(code, err, *needles, exit_code=2):
    assert code == exit_code, err
    assert err.startswith("swingdrive: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for n in needles:
        assert n in err, (n, err)


@pytest.fixture
def cfg(tmp_path):
    p = tmp_path / "cfg.toml"
    p.write_text("[design]\nring_teeth = 12\n[errors]\nwg_eccentricity = {magnitude = 0.006}\n")
    return p


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    d = tmp_path_factory.mktemp("rec")
    rec = d / "rec.csv"
    assert main(["rig", "simulate", "--orders", "12:40", "--out", str(rec), "--duration-s", "0.5"]) == 0
    return rec


# --- 1. data loss: an output that resolves to an input is refused before any work ---------------------

@pytest.mark.parametrize("argv", [
    ["te", "{cfg}", "--csv", "{cfg}"],
    ["te", "{cfg}", "--plot", "{link}"],  # a symbolic link to the config
    ["te", "{cfg}", "--csv", "{hard}"],  # a hard link to the config
    ["tolerance", "{cfg}", "--csv", "{cfg}", "--samples", "10"],
    ["profile", "{cfg}", "--out", "{cfg}", "--format", "csv"],
    ["te", "{cfgt}", "--csv", "{table}"],  # the measured WG table the config names
    ["rig", "simulate", "{cfg}", "--out", "{cfg}", "--format", "csv"],
])
def test_an_output_naming_an_input_is_refused_and_the_input_is_unchanged(capsys, tmp_path, cfg, argv):
    table = tmp_path / "wg.csv"
    table.write_text("angle_deg,deviation_mm\n0,0\n90,0.001\n180,0\n270,-0.001\n")
    cfgt = tmp_path / "cfgt.toml"
    cfgt.write_text('[errors]\nwg_profile = {table = "wg.csv"}\n')
    (tmp_path / "link.png").symlink_to(cfg)
    os.link(cfg, tmp_path / "hard.csv")
    subs = {"cfg": str(cfg), "link": str(tmp_path / "link.png"), "hard": str(tmp_path / "hard.csv"),
            "cfgt": str(cfgt), "table": str(table)}
    before = {p: sha(p) for p in (cfg, table, cfgt)}
    code, out, err = run(capsys, *[a.format(**subs) for a in argv])
    one_line_error(code, err, "is an input of this command", "refusing to overwrite an input")
    assert out == ""
    assert {p: sha(p) for p in before} == before


def test_rig_analyze_never_replaces_the_recording(capsys, recording):
    before = sha(recording)
    code, out, err = run(capsys, "rig", "analyze", str(recording), "--csv", str(recording), "-q")
    one_line_error(code, err, f"--csv={str(recording)!r}: is an input of this command")
    assert sha(recording) == before


def test_two_outputs_naming_one_file_are_refused(capsys, tmp_path):
    p = str(tmp_path / "a.png")
    code, out, err = run(capsys, "te", "--csv", p, "--plot", p)
    one_line_error(code, err, "names the same file as --csv")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.sampled_from(["", ".", "..", "a", "b.csv", "cfg.toml", "x/", "./", "//", "\u00e9", "a" * 300, " "]),
                min_size=1, max_size=4))
def test_the_output_guard_never_lets_an_input_through_and_never_crashes(tmp_path, parts):
    # Property: for any path text built from awkward pieces, check_output either refuses with a
    # ConfigError or returns a path that is not the input, and leaves nothing behind.
    cfg = tmp_path / "cfg.toml"
    cfg.write_text("[design]\n")
    text = str(tmp_path) + "/" + "/".join(parts)
    listing = sorted(os.listdir(tmp_path))
    try:
        path = check_output(text, "--out", inputs=[("config", str(cfg))])
    except ConfigError as exc:
        assert str(exc).startswith("--out=")
    else:
        assert not same_file(path, cfg)
    assert sorted(os.listdir(tmp_path)) == listing


# --- 5, 6. nesting and sizes ------------------------------------------------------------------------

def test_deeply_nested_toml_is_one_line(capsys, tmp_path):
    p = tmp_path / "deep.toml"
    p.write_text("[design]\nring_teeth = " + "[" * 500 + "]" * 500 + "\n")
    code, out, err = run(capsys, "design", str(p))
    one_line_error(code, err, "nested 500 deep")
    with pytest.raises(ConfigError, match="nested"):
        loads_config("a = " + "[" * 5000 + "]" * 5000)


@pytest.mark.parametrize("value", ["1e20", "9223372036854775807", "100002"])
def test_tooth_counts_are_bounded(value):
    with pytest.raises(DesignError, match=rf"ring_teeth=.*: at most {MAX_TEETH} teeth"):
        loads_config(f"[design]\nring_teeth = {value}\nwaves = 2\n")


def test_a_grid_too_large_for_memory_is_refused_with_the_step_that_fits(capsys):
    code, out, err = run(capsys, "te", "--step-deg", "0.001")
    # 360 deg x ratio 6 / 0.001 deg = 2.16e6 points x 10 teeth, above the 4e6 tooth-points bound
    one_line_error(code, err, "--step-deg=0.001: 2160000 points x 10 teeth", "choose step_deg >= 0.0054")


def test_exact_monte_carlo_refuses_a_grid_too_coarse_for_its_orders(capsys):
    # 360 deg steps: 6 points per ring revolution, Nyquist order 3 < Zk = 12 (as the linear model says)
    code, out, err = run(capsys, "tolerance", "--model", "exact", "--step-deg", "360", "--samples", "4", "--quiet")
    one_line_error(code, err, "orders: 12 is not an integer in [1, 3]")


# --- 8. write failures ------------------------------------------------------------------------------

@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_a_full_disk_is_one_line_naming_the_output(capsys):
    code, out, err = run(capsys, "te", "--csv", "/dev/full")
    one_line_error(code, err, "--csv=/dev/full: cannot write (No space left on device)")


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
@pytest.mark.parametrize("argv", [["design", "--json"], ["te", "--json", "--step-deg", "5"]])
def test_stdout_on_a_full_disk_is_one_line(argv):
    with open("/dev/full", "w") as full:
        p = subprocess.run([sys.executable, "-m", "swingdrive.cli.main", *argv], stdout=full, stderr=subprocess.PIPE,
                           text=True, env={**os.environ, "PYTHONPATH": SRC}, timeout=120)
    assert p.returncode == 2
    assert p.stderr == "swingdrive: error: standard output: cannot write (No space left on device)\n"


@pytest.mark.parametrize("option", ["--plot", "--csv"])
def test_a_name_too_long_is_refused_before_work(capsys, tmp_path, option):
    code, out, err = run(capsys, "te", option, str(tmp_path / ("a" * 300 + ".png")))
    one_line_error(code, err, f"{option}=", "the file name is too long for the file system", "(304 bytes in one name")


def test_profile_out_too_long(capsys, tmp_path):
    code, out, err = run(capsys, "profile", "--out", str(tmp_path / ("p" * 300 + ".csv")))
    one_line_error(code, err, "--out=", "too long")


def test_a_failed_write_leaves_no_partial_file(tmp_path, monkeypatch, capsys):
    # A write failing half-way (here: the plot) must not leave the half-written CSV this run created.
    import matplotlib.figure

    def full(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full)
    csv_path, png = tmp_path / "c.csv", tmp_path / "p.png"
    code, out, err = run(capsys, "te", "--csv", str(csv_path), "--plot", str(png))
    one_line_error(code, err, "No space left on device")
    assert not csv_path.exists() and not png.exists()


# --- 9. no valid point ------------------------------------------------------------------------------

def test_verify_says_when_no_valid_point_exists(capsys, tmp_path):
    p = tmp_path / "v.toml"
    p.write_text("[design]\nring_teeth = 13\nwaves = 12\n[errors]\nwg_eccentricity = {magnitude = 0.006}\n")
    code, out, err = run(capsys, "verify", str(p), "--step-deg", "30")
    assert code == 0
    assert "nan" not in out and "0.00 " not in out
    assert "wg_eccentricity: no valid point" in out
    code, out, err = run(capsys, "verify", str(p), "--step-deg", "30", "--json")
    v = json.loads(out)["paper_vs_exact"]["wg_eccentricity"]
    assert v["valid_points"] == 0 and v["exact_peak_to_peak_deg"] is None


# --- 10. the rig reader -----------------------------------------------------------------------------

def test_a_truncated_gzip_recording_is_a_data_error(capsys, tmp_path, recording):
    gz = tmp_path / "rec.csv.gz"
    gz.write_bytes(gzip.compress(recording.read_bytes())[:3000])
    code, out, err = run(capsys, "rig", "analyze", str(gz), "-q")
    one_line_error(code, err, "rec.csv.gz: cannot be read", "truncated or damaged", exit_code=3)


def test_a_truncated_gzip_recording_exits_cleanly_in_a_process_of_its_own(tmp_path):
    # in-process the error is right; at interpreter exit a CSV read-ahead thread left reading the closed
    # file aborted the process ("terminate called", exit 134). A race: before the fix it aborted in 3 runs
    # of 4 on a busy machine and in none of 8 on a quiet one, so this test catches it only sometimes
    full = tmp_path / "full.csv.gz"
    assert main(["rig", "simulate", "--out", str(full), "--duration-s", "2"]) == 0
    gz = tmp_path / "rec.csv.gz"
    gz.write_bytes(full.read_bytes()[:20_000])  # ~2 % of the file: the reader is mid-stream when it ends
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src")}
    for _ in range(4):
        r = subprocess.run([sys.executable, "-m", "swingdrive.cli.main", "rig", "analyze", str(gz), "-q"],
                           capture_output=True, text=True, env=env, timeout=120)
        assert r.returncode == 3, (r.returncode, r.stderr[-500:])
        assert "terminate called" not in r.stderr and "truncated or damaged" in r.stderr


@pytest.mark.parametrize("row", [1, -1])
def test_a_corrupt_timestamp_is_a_data_error(capsys, tmp_path, recording, row):
    lines = recording.read_text().splitlines()
    cells = lines[row].split(",")
    cells[0] = "1e18"
    lines[row] = ",".join(cells)
    bad = tmp_path / "t.csv"
    bad.write_text("\n".join(lines) + "\n")
    code, out, err = run(capsys, "rig", "analyze", str(bad), "-q")
    assert code == 3 and "Traceback" not in err and err.count("\n") == 1
    assert "time_s jumps by" in err or "time runs backwards" in err


@pytest.mark.parametrize("argv, needle", [
    (["--torque-col", "input_deg"], "--torque-col='input_deg': the column is already the input column"),
    (["--time-col", ""], "--time-col='': must name a column of the file"),
    (["--input-col", " "], "--input-col=' ': must name a column of the file"),
    (["--input-lines", "0"], "argument --input-lines: '0': must be an integer from 1"),
    (["--gap-factor", "-1"], "argument --gap-factor: '-1': must be a number > 1"),
])
def test_rig_column_and_encoder_options_name_the_option(capsys, recording, argv, needle):
    try:
        code, out, err = run(capsys, "rig", "analyze", str(recording), "-q", *argv)
    except SystemExit as exc:  # argparse
        code, (_out, err) = exc.code, capsys.readouterr()
    one_line_error(code, err, needle)


# --- 11. the scheduler ------------------------------------------------------------------------------

@pytest.mark.parametrize("address", ["foo", "tcp://", "host:99999", "http://x:1/y"])
def test_a_malformed_scheduler_address_fails_at_once(capsys, address):
    code, out, err = run(capsys, "tolerance", "--scheduler", address, "--samples", "10", "--quiet")
    one_line_error(code, err, "--scheduler=", "must be a dask.distributed address [tcp://]host:port", "'local'")


def test_scheduler_local_starts_a_local_cluster_with_the_same_result():
    from swingdrive.analysis.tolerance import monte_carlo

    # The streams of assembly i do not depend on where its chunk runs: identical statistics.
    a = monte_carlo(Design(), samples=500, seed=3)
    b = monte_carlo(Design(), samples=500, seed=3, scheduler="local")
    assert np.array_equal(a.peak_to_peak, b.peak_to_peak)


# --- 12-15. messages --------------------------------------------------------------------------------

def test_the_fit_rule_names_the_parameter_that_broke_it():
    with pytest.raises(DesignError, match=r"^base_radius=1e\+06 mm, roller_radius=6 mm, .*: the roller would not fit"):
        Design(base_radius=1e6)


def test_the_collision_rule_names_the_tooth_count():
    with pytest.raises(DesignError, match=r"^ring_teeth=500, .*: neighbouring rollers collide"):
        Design(ring_teeth=500)


def test_a_huge_echoed_value_is_cut():
    with pytest.raises(DesignError) as exc:
        Design(motion_law="x" * 1_000_000)
    assert len(str(exc.value)) < 400 and "(1000000 characters)" in str(exc.value)


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=5000))
def test_every_message_stays_bounded(text):
    # Property: whatever a user pastes, the message keeps its head and stays below MESSAGE_CHARS + ~60.
    msg = cut_message(f"key={text!r}: rule")
    assert len(msg) <= MESSAGE_CHARS + 60
    assert msg.startswith("key=")


def test_a_device_is_not_a_regular_file(capsys):
    code, out, err = run(capsys, "design", "/dev/null")
    one_line_error(code, err, "config='/dev/null': not a regular file")


@pytest.mark.parametrize("argv, needle", [
    (["te", "--csv", ""], "--csv='': must name a file"),
    (["paper", "--out", ""], "--out='': must name a folder"),
    (["te", "--plot", "x.png/"], "--plot='x.png/': ends in '/'"),
    (["tolerance", "--orders", ","], "--orders=',': must be comma-separated positive integers"),
    (["tolerance", "--orders", ""], "--orders='': must be comma-separated positive integers"),
])
def test_empty_or_malformed_outputs_and_lists_are_refused(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    one_line_error(code, err, needle)


def test_library_argument_names_become_the_options_typed(capsys, recording):
    code, out, err = run(capsys, "te", "--step-deg", "-1")
    one_line_error(code, err, "--step-deg=-1.0: must be a positive number of degrees")


def test_json_infinity_is_the_string_inf_and_nan_is_null():
    doc = to_jsonable({"a": math.inf, "b": -np.inf, "c": np.nan, "d": np.array([1.0, np.inf]), "e": np.float32(2)})
    assert doc == {"a": "inf", "b": "-inf", "c": None, "d": [1.0, "inf"], "e": 2.0}
    json.dumps(doc, allow_nan=False)  # strict JSON


finite_or_not = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6), st.booleans(),
                          st.none(), st.text(max_size=5))


@settings(max_examples=200, deadline=None)
@given(st.recursive(finite_or_not, lambda c: st.one_of(st.lists(c, max_size=4), st.dictionaries(st.text(max_size=3), c, max_size=4)),
                    max_leaves=20))
def test_to_jsonable_always_gives_strict_json(value):
    # Property: any nesting of numbers (inf, nan included) serialises as strict JSON, inf as "inf".
    text = json.dumps(to_jsonable(value), allow_nan=False)
    if isinstance(value, float) and math.isinf(value):
        assert json.loads(text) == ("inf" if value > 0 else "-inf")


# --- configs: mutated files never give a traceback --------------------------------------------------

MUTATIONS = ["", "[", "]", "=", "\"", "'", "\x00", "\xff", "[[", "{", "}", "1e999", "nan", "inf", "-0", "9" * 30,
             "\n[design]\n", "\n[errors]\n", " = [", "table = '/etc/passwd'", "ring_teeth = ", "[[[[[[[[[["]


BASE_CONFIG = ("[design]\nring_teeth = 12\nwaves = 2\nroller_radius = 6.0\n[errors]\n"
               "wg_eccentricity = {magnitude = 0.006, phase_deg = 60}\nrod_length = [0.006, 0, 0, 0, 0, 0, 0, 0, 0, 0]\n"
               "[tolerances]\nwg_eccentricity = {tolerance = 0.006}\n")


def test_the_config_the_mutations_start_from_is_valid():
    cfg = loads_config(BASE_CONFIG)
    assert cfg.design.movable_teeth == 10 and "wg_eccentricity" in cfg.tolerances


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.integers(0, 400), st.sampled_from(MUTATIONS), st.integers(0, 3))
def test_a_mutated_config_is_a_user_error_or_a_valid_config(tmp_path, at, insert, cut):
    # Property: splice junk into a real config; loading it either works or raises a SwingdriveError.
    base = BASE_CONFIG
    at = min(at, len(base))
    text = base[:at] + insert + base[at + cut:]
    p = tmp_path / "m.toml"
    p.write_bytes(text.encode("utf-8", "surrogateescape") if "\xff" not in insert else text.encode("latin-1", "replace"))
    try:
        load_config(p)
    except SwingdriveError as exc:
        assert "Traceback" not in str(exc) and len(str(exc)) <= MESSAGE_CHARS + 60
