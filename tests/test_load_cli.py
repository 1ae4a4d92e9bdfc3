"""CLI of the loaded drive: `load`, `stiffness`, `design` capacity, `paper` loaded row; bad input."""

import json

import pytest

from swingdrive.cli.main import main
from swingdrive.design import Design
from swingdrive.load import LoadSpec, torque_capacity

TOOTH_KEYS = {"tooth", "force_wg_N", "force_ring_N", "pressure_wg_MPa", "pressure_ring_MPa", "radius_wg_mm", "radius_ring_mm"}


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_load_json_has_the_issue_keys(capsys):
    code, out, err = run(capsys, "load", "--torque", "20", "--wg-angle", "0,9", "--json")
    assert code == 0 and err == ""
    d = json.loads(out)
    assert d["torque_Nm"] == 20.0 and len(d["points"]) == 2 and "summary" in d
    p = d["points"][0]
    assert {"wg_angle_deg", "deviation_arcsec", "input_torque_Nm", "stiffness_Nm_per_arcmin", "teeth"} <= set(p)
    assert len(p["teeth"]) == 10 and all(TOOTH_KEYS <= set(t) for t in p["teeth"])
    assert p["deviation_arcsec"] < 0  # forward torque: the ring winds up behind
    assert p["input_torque_Nm"] * 6 == pytest.approx(20.0, rel=1e-9)  # error-free: T_in i = T
    # every tooth listed, the unloaded ones with force 0
    assert any(t["force_ring_N"] == 0.0 for t in p["teeth"]) and any(t["force_ring_N"] > 0 for t in p["teeth"])


def test_load_table_and_step(capsys):
    code, out, _ = run(capsys, "load", "--step-deg", "30")
    assert code == 0 and "ring deviation, mean" in out and "torque capacity" in out


def test_stiffness_json_and_plot(capsys, tmp_path):
    png = tmp_path / "curve.png"
    code, out, _ = run(capsys, "stiffness", "--wg-angle", "0,12,24", "--n-torque", "21", "--plot", str(png), "--json")
    assert code == 0 and png.stat().st_size > 5000
    d = json.loads(out)
    assert {"rated_torque_Nm", "points", "summary", "curve"} <= set(d)
    assert len(d["points"]) == 3
    assert {"wg_angle_deg", "lost_motion_arcmin", "backlash_arcmin", "rigidity_Nm_per_arcmin", "preload_N"} <= set(d["points"][0])
    torques = [c["torque_Nm"] for c in d["curve"]]
    assert torques[0] == -d["rated_torque_Nm"] and torques[-1] == d["rated_torque_Nm"]
    code, out, _ = run(capsys, "stiffness", "--wg-angle", "0")
    assert code == 0 and "lost motion" in out and "torsional rigidity" in out


def test_design_reports_torque_capacity(capsys):
    code, out, _ = run(capsys, "design", "--json")
    assert code == 0
    assert json.loads(out)["torque_capacity_Nm"] == pytest.approx(torque_capacity(Design(), LoadSpec()), rel=1e-12)


def test_paper_adds_the_loaded_row(capsys, tmp_path):
    code, out, _ = run(capsys, "paper", "--out", str(tmp_path / "p"), "--step-deg", "2", "--models", "linear", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["conditions"]["loaded_torque_Nm"] == 20.0
    row = [r for r in d["summary"] if r["error"] == "combined_loaded"][0]
    single = [r for r in d["summary"] if r["error"] == "combined"][0]
    # the assembled, loaded drive averages its teeth: far below one tooth's TE (docs/load.md)
    assert row["linear_peak_to_peak_deg"] < 0.1 * single["linear_peak_to_peak_deg"]
    assert (tmp_path / "p" / "loaded_20Nm.png").stat().st_size > 5000


@pytest.mark.parametrize("table, argv, message", [
    ("rated_torque = 0", ["stiffness"], "[load].rated_torque=0 N·m: must be positive"),
    ('contact_law = "linear"', ["load"], "[load].contact_stiffness: required with contact_law = 'linear' (N/mm per contact)"),
    ("face_width = 0", ["load"], "[load].face_width=0 mm: must be positive"),
    ("torque = nan", ["load"], "[load].torque=nan: must be finite [N·m]"),
])
def test_bad_load_table_is_one_line_exit_2(capsys, tmp_path, table, argv, message):
    cfg = tmp_path / "d.toml"
    cfg.write_text(f"[load]\n{table}\n")
    code, out, err = run(capsys, *argv, str(cfg))
    assert code == 2 and out == ""
    assert err.strip() == f"swingdrive: error: {message}" and len(err.strip().splitlines()) == 1


def test_nan_torque_option_is_one_line_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["load", "--torque", "nan"])
    assert exc.value.code == 2
    assert "argument --torque: 'nan': must be a finite number [N·m]" in capsys.readouterr().err


def test_torque_beyond_capacity_warns_and_strict_refuses(capsys):
    code, out, err = run(capsys, "load", "--torque", "500", "--wg-angle", "0")
    assert code == 0 and "warning: torque=500 N·m: beyond the torque capacity 199.5 N·m" in err
    code, out, err = run(capsys, "load", "--torque", "500", "--wg-angle", "0", "--strict")
    assert code == 2 and out == "" and "(--strict)" in err


def test_preload_above_allowable_warns(capsys, tmp_path):
    cfg = tmp_path / "d.toml"
    cfg.write_text("[errors]\nwg_profile = 0.01\n[load]\nrated_torque = 50\n")  # 10 um oversize: heavy preload
    code, out, err = run(capsys, "stiffness", str(cfg), "--wg-angle", "0,18", "--n-torque", "5")
    assert code == 0 and "preload: the contact pressure at zero torque" in err
    code, out, err = run(capsys, "stiffness", str(cfg), "--wg-angle", "0,18", "--n-torque", "5", "--strict")
    assert code == 2 and "(--strict)" in err
