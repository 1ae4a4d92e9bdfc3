"""The HTML/PDF report: self-contained, complete, numbers from the library, user mistakes as messages."""

from __future__ import annotations

import base64
import re

import numpy as np
import pytest

from swingdrive.cli.main import main
from swingdrive.config import loads_config
from swingdrive.exceptions import ConfigError
from swingdrive.report import ReportOptions, build_report

FAST = ReportOptions(step_deg=2.0, samples=2000)  # 540 points per ring revolution: enough to test layout, fast
TOL_CONFIG = """
[design]
swing_coefficient = 0.17
[errors]
rod_length = 0.006
wg_eccentricity = {magnitude = 0.006, phase_deg = 60}
[tolerances]
rod_length = {tolerance = 0.006}
ring_eccentricity = {tolerance = 0.01}
"""


def _attr_values(html, attr):
    return re.findall(rf'\b{attr}\s*=\s*"([^"]*)"', html)


@pytest.fixture(scope="module")
def paper_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "report.html"
    result = build_report(None, out, pdf=True, options=FAST)
    return result, out.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def tol_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "tol.html"
    result = build_report(loads_config(TOL_CONFIG), out, options=FAST)
    return result, out.read_text(encoding="utf-8")


def test_report_is_self_contained(paper_report):
    _, html = paper_report
    srcs, hrefs = _attr_values(html, "src"), _attr_values(html, "href")
    assert srcs, "the report has inline figures"
    assert all(s.startswith("data:image/png;base64,") for s in srcs), srcs[:3]
    assert all(h.startswith("#") for h in hrefs), hrefs  # only links to its own sections
    assert "<script" not in html and "<link" not in html and "url(" not in html
    for s in srcs:  # every figure is a real PNG
        assert base64.b64decode(s.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"


def test_report_has_the_sections(paper_report):
    result, html = paper_report
    for sid in ("design", "drawing", "profiles", "te"):
        assert f'<section id="{sid}">' in html
        assert sid in result["sections"]
    # no [tolerances]: the study is omitted with a note, not silently
    assert '<section id="tolerance">' in html and "tolerance study and sensitivity omitted" in html
    assert any("omitted" in n for n in result["omitted"])


def test_report_numbers_come_from_the_library(paper_report):
    from swingdrive.design import Design
    from swingdrive.kinematics import design_summary
    from swingdrive.te import paper_errors, transmission_error

    _, html = paper_report
    d = Design()
    s = design_summary(d)
    assert f"<td>{s['beta0_deg']:.6g}</td>" in html
    assert f"margin {s['ring_undercut_margin_mm']:.4g} mm" in html
    # no [errors]: the paper's conditions; the combined max |TE| of the loaded linear model in the table
    res = transmission_error(d, paper_errors(d), model="linear", combine="loaded", step_deg=FAST.step_deg)
    assert "paper&#x27;s study conditions" in html or "paper's study conditions" in html
    assert f"<td>{np.degrees(res.max_abs()) * 3600:.6g}</td>" in html


def test_pdf_has_one_page_per_figure_plus_text(paper_report, tmp_path):
    result, html = paper_report
    data = open(result["pdf"], "rb").read()
    assert data.startswith(b"%PDF")
    pages = len(re.findall(rb"/Type\s*/Page[^s]", data))
    figures = html.count("<figure>")
    assert pages == result["pdf_pages"]
    assert pages >= figures + 1  # at least one text page of tables, then every figure


def test_tolerance_and_sensitivity_sections(tol_report):
    from swingdrive.analysis.tolerance import monte_carlo, tolerances_from_table

    result, html = tol_report
    cfg = loads_config(TOL_CONFIG)
    assert '<section id="tolerance">' in html and "2000 assemblies" in html
    # the table's p95 of the peak-to-peak is the library's for the same seed (seed 0)
    res = monte_carlo(cfg.design, tolerances_from_table(cfg.tolerances, cfg.design), samples=2000, seed=0)
    p95 = res.summary()["peak_to_peak_deg"]["p95"] * 3600
    assert f"<td>{p95:.6g}</td>" in html
    assert "ring_eccentricity" in html and "rod_length" in html  # the toleranced features are listed
    assert "tolerance" in result["sections"] and "sensitivity" in result["sections"] and not result["omitted"]


def test_sensitivity_section_shows_the_library_indices(tol_report):
    from swingdrive.analysis.sensitivity import sobol_indices

    _, html = tol_report
    cfg = loads_config(TOL_CONFIG)
    sec = html.split('<section id="sensitivity">')[1].split("</section>")[0]
    assert sec.count("<figure>") == 1
    res = sobol_indices(cfg.design, cfg.tolerances, samples=1024, seed=0)  # the report's settings
    for g, s1, st in zip(res.groups, res.S1, res.ST):
        assert f"<tr><td>{g}</td><td>{s1:.6g}</td>" in sec
        assert f"<td>{st:.6g}</td>" in sec


def test_sensitivity_needs_two_groups(tmp_path):
    cfg = loads_config("[tolerances]\nrod_length = {tolerance = 0.006}\n")
    result = build_report(cfg, tmp_path / "r.html", options=FAST)
    assert any("at least two toleranced error groups" in n for n in result["omitted"])


def test_errors_table_drives_the_te_section(tol_report):
    _, html = tol_report
    te = html.split('<section id="te">')[1].split("</section>")[0]
    assert "config&#x27;s [errors] table" in te or "config's [errors] table" in te
    rows = re.findall(r"<tr><td>(\w+)</td>", te)
    # only the errors given in [errors] get their own curve, plus the combined one
    assert {"rod_length", "wg_eccentricity", "combined"} <= set(rows)
    assert "ring_profile" not in rows


def test_rig_section(tmp_path):
    from swingdrive.design import Design
    from swingdrive.rig.synth import VirtualRig, write_recording
    from swingdrive.rig.virtual import simulate_config
    from swingdrive.te import paper_errors

    d = Design()
    rec = write_recording(tmp_path / "rec.csv", simulate_config(d, paper_errors(d), VirtualRig(duration_s=1.0, sample_rate_hz=5000),
                                                                 model="linear"))
    out = tmp_path / "r.html"
    result = build_report(None, out, recording=rec, options=FAST)
    html = out.read_text()
    assert "rig" in result["sections"]
    sec = html.split('<section id="rig">')[1].split("</section>")[0]
    assert "Measured against the model" in sec and sec.count("<figure>") == 2
    assert "paper_criterion_met" in sec


def test_bad_inputs_are_messages(tmp_path):
    with pytest.raises(ConfigError, match=r"the folder .* does not exist"):
        build_report(None, tmp_path / "nowhere" / "r.html")
    with pytest.raises(ConfigError, match=r"is a directory"):
        build_report(None, tmp_path)
    with pytest.raises(ConfigError, match=r"--recording=.*no such file"):
        build_report(None, tmp_path / "r.html", recording=tmp_path / "missing.csv")
    bad = loads_config("[tolerances]\nrod_length = {tolerance = -1}\n")
    with pytest.raises(ConfigError, match=r"\[tolerances\]\.rod_length"):
        build_report(bad, tmp_path / "r.html", options=FAST)


def test_cli_report(tmp_path, capsys):
    cfg = tmp_path / "drive.toml"
    cfg.write_text("[design]\nswing_coefficient = 0.16\n")
    out = tmp_path / "drive.html"
    assert main(["report", str(cfg), "--out", str(out), "--step-deg", "3", "--pdf"]) == 0
    assert out.is_file() and out.with_suffix(".pdf").is_file()
    assert "drive.toml" in out.read_text()
    assert f"wrote {out}" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["report", "--out", "x.txt"], r"--out='x.txt': the report is an HTML file"),
    (["report", "missing.toml", "--out", "x.html"], r"config='missing.toml': no such file"),
    (["report", "--out", "x.html", "--step-deg", "abc"], r"--step-deg='abc': must be a positive number"),
    (["report", "--out", "x.html", "--samples", "0"], r"--samples=0: must be an integer >= 1"),
])
def test_cli_report_mistakes(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert re.search(message, err), err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_cli_report_bad_config_key(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[design]\nroller_radus = 6\n")
    assert main(["report", str(cfg), "--out", str(tmp_path / "r.html")]) == 2
    assert "unknown key 'roller_radus' (did you mean 'roller_radius'?)" in capsys.readouterr().err
