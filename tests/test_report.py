"""The HTML/PDF report: self-contained, complete, numbers from the library, laid out as an A4 document,
user mistakes as messages."""

from __future__ import annotations

import base64
import os
import re
import shutil
import struct
import subprocess

import numpy as np
import pytest

from swingdrive.cli.main import main
from swingdrive.config import loads_config
from swingdrive.exceptions import ConfigError
from swingdrive.report import ReportOptions, build_report
from swingdrive.report.names import num

FAST = ReportOptions(step_deg=2.0, samples=2000)  # 540 points per ring revolution: enough to test layout, fast
NO_PAPER = ReportOptions(step_deg=2.0, samples=2000, paper_section=False)
TOL_CONFIG = """
[design]
swing_coefficient = 0.17
[errors]
rod_length = 0.006
wg_eccentricity = {magnitude = 0.006, phase_deg = 60}
[tolerances]
rod_length = {tolerance = 0.006}
ring_eccentricity = {tolerance = 0.01}
[report]
project = "Joint 3 reducer"
part = "SRD-12 ratio 6"
revision = "C"
author = "A. Engineer"
date = "2026-12-15"
te_peak_to_peak_limit_arcsec = 60
yield_percent = 95
"""


def _attr_values(html, attr):
    return re.findall(rf'\b{attr}\s*=\s*"([^"]*)"', html)


def _section(html, sid):
    return html.split(f'<section id="{sid}">')[1].split("</section>")[0]


@pytest.fixture(scope="module")
def paper_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "report.html"
    result = build_report(None, out, pdf=True, options=FAST)
    return result, out.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def tol_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "tol.html"
    result = build_report(loads_config(TOL_CONFIG), out, pdf=True, options=NO_PAPER)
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


def test_report_has_the_sections_summary_first(paper_report):
    result, html = paper_report
    assert result["sections"][0] == "summary" and result["sections"][-1] == "appendix"
    for sid in ("summary", "design", "drawing", "te", "paper", "appendix"):
        assert f'<section id="{sid}">' in html
    assert html.index('<section id="summary">') < html.index('<section id="design">')
    # no [tolerances]: the study is omitted with a note, not silently
    assert "tolerance study and sensitivity omitted" in _section(html, "tolerance")
    assert any("omitted" in n for n in result["omitted"])


def test_summary_rows_are_the_design_checks(paper_report):
    from swingdrive.checks import design_checks
    from swingdrive.design import Design

    result, html = paper_report
    rows = {r["requirement"]: r for r in result["summary"]}
    for c in design_checks(Design()):
        assert rows[f"Design: {c.name}"]["status"] == c.status.upper()
    failed = [r for r in result["summary"] if r["status"] == "FAIL"]
    assert ("Overall: FAIL" in _section(html, "summary")) == bool(failed)


def test_report_numbers_come_from_the_library(paper_report):
    from swingdrive.design import Design
    from swingdrive.kinematics import design_summary
    from swingdrive.te import paper_errors, transmission_error

    _, html = paper_report
    d = Design()
    s = design_summary(d)
    design = _section(html, "design")
    # plain names with symbols and units, four significant figures
    assert re.search(rf"<td>Base swing angle</td><td>β0</td><td class=\"num\">{num(s['beta0_deg'])} deg</td>", design)
    assert "beta0_deg" not in design and "True" not in design and "False" not in design  # raw keys live in the appendix
    assert "beta0_deg" in _section(html, "appendix")
    # no [errors]: the paper's conditions; the combined peak-to-peak of the loaded linear model, in arcsec
    res = transmission_error(d, paper_errors(d), model="linear", combine="loaded", step_deg=FAST.step_deg)
    te = _section(html, "te")
    assert "paper&#39;s study conditions" in te or "paper's study conditions" in te
    assert f"<td class=\"num\">{num(np.degrees(res.peak_to_peak()) * 3600)}</td>" in te


def test_values_below_the_resolution_show_as_zero(tmp_path):
    """A swing-rod length error of 1e-12 mm gives a TE of a few 1e-9 arcsec (the TE is linear in the error:
    about 22 arcsec per 0.006 mm), far below the 1e-6 arcsec resolution: the library returns that number,
    the report prints 0 and states the resolution once. (Round-off of cancelling terms, 1e-13 arcsec,
    is treated the same way.)"""
    from swingdrive.config import errors_from_table
    from swingdrive.resolution import TE_RESOLUTION_ARCSEC
    from swingdrive.te import transmission_error

    cfg = loads_config("[errors]\nrod_length = 1e-12\n")
    # rigid: the kinematic TE alone (a loaded drive adds its elastic wind-up, which is not small)
    raw = transmission_error(cfg.design, errors_from_table(cfg.errors, cfg.design), combine="rigid", step_deg=4.0)
    assert 0 < np.degrees(raw.max_abs()) * 3600 < TE_RESOLUTION_ARCSEC
    out = tmp_path / "tiny.html"
    build_report(cfg, out, options=ReportOptions(combine="rigid", step_deg=4.0, paper_section=False))
    te = _section(out.read_text(), "te")
    row = re.search(r"<tr><td>Swing-rod length error</td>(.*?)</tr>", te).group(1)
    assert re.findall(r"<td class=\"num\">([^<]*)</td>", row)[:3] == ["0", "0", "0"]
    assert te.count("model&#39;s resolution") + te.count("model's resolution") == 1
    assert not re.search(r"class=\"num\">[^<]*e-", te)  # no 4e-09 in any table cell of the TE section


def test_paper_figures_carry_the_papers_values(paper_report):
    from swingdrive.te.study import PAPER_CLAIMS

    _, html = paper_report
    sec = _section(html, "paper")
    assert sec.count("<figure>") == 7  # Fig. 6a-g
    for key in ("max_rod_length_deg", "max_wg_eccentricity_deg"):
        assert f"<td class=\"num\">{num(PAPER_CLAIMS[key] * 3600)}″</td>" in sec  # 133.2″ and 64.80″
    assert sec.count("the dash-dot lines are the paper&#39;s stated maximum") + sec.count("the dash-dot lines are the paper's stated maximum") == 2


def test_paper_figure_draws_the_stated_maximum():
    """The stated maximum is drawn as two horizontal lines at +-0.037 deg = +-133.2 arcsec on Fig. 6d."""
    from swingdrive.design import PAPER_DESIGN
    from swingdrive.report import figures as F
    from swingdrive.te.study import paper_study

    st = paper_study(PAPER_DESIGN, models=("linear",), step_deg=4.0)
    fig = F.paper_figure(st.curves, "rod_length", ("linear",), {"max_arcsec": 0.037 * 3600}, PAPER_DESIGN.ratio)
    ys = sorted(float(line.get_ydata()[0]) for line in fig.axes[0].get_lines() if len(set(line.get_ydata())) == 1)
    F.plt.close(fig)
    assert ys[0] == pytest.approx(-133.2) and ys[-1] == pytest.approx(133.2)


def _overlap(a, b):
    return not (a.x1 <= b.x0 or b.x1 <= a.x0 or a.y1 <= b.y0 or b.y1 <= a.y0)


def test_legends_sit_outside_the_curves_and_axes_do_not_force_zero():
    from swingdrive.design import Design
    from swingdrive.report import data as D
    from swingdrive.report import figures as F
    from swingdrive.te import paper_errors

    d = Design()
    models = D.te_models(d, paper_errors(d, "rod_length"), step_deg=4.0)
    fig = F.te_models_figure(models)
    fig.canvas.draw()
    ax = fig.axes[0]
    renderer = fig.canvas.get_renderer()
    assert not _overlap(ax.get_legend().get_window_extent(renderer), ax.get_window_extent(renderer))
    # the rod-length error shifts the output by about -22 arcsec with a small ripple: the axis spans
    # the curves, it is not stretched to 0
    _, hi = ax.get_ylim()
    F.plt.close(fig)
    assert hi < 0.0


def _png_size(path):
    with open(path, "rb") as fh:
        head = fh.read(24)
    return struct.unpack(">II", head[16:24])


def _need_poppler(tool):
    """poppler's tools render and read the PDF: a local run without them skips (saying how to install),
    CI (``CI=true``, as ``.ci/run`` sets and installs them) fails, so that a green CI has read the pages."""
    if shutil.which(tool) is None:
        why = f"needs poppler's {tool} (Debian/Ubuntu: apt-get install poppler-utils)"
        if os.environ.get("CI", "").strip().lower() in ("1", "true", "yes"):
            pytest.fail(f"{why}; CI must run this test", pytrace=False)
        pytest.skip(why)


def test_pdf_pages_are_a4_and_counted(tol_report, tmp_path):
    """Render every page with pdftoppm at 72 dpi (1 px per point): A4 is 595.28 x 841.89 pt, which
    pdftoppm rounds up to 596 x 842 px (a pixel of rounding either way is allowed)."""
    _need_poppler("pdftoppm")
    result, html = tol_report
    subprocess.run(["pdftoppm", "-png", "-r", "72", result["pdf"], str(tmp_path / "page")], check=True, timeout=120)
    pages = sorted(tmp_path.glob("page-*.png"))
    assert len(pages) == result["pdf_pages"] >= 3
    for p in pages:
        w, h = _png_size(p)
        assert abs(w - 595.28) <= 1.0 and abs(h - 841.89) <= 1.0, (p.name, w, h)
    # every figure is in the PDF: more figures than pages would mean some were lost
    assert result["figures"] == html.count("<figure>")


def test_pdf_title_block_header_and_page_numbers(tol_report, tmp_path):
    _need_poppler("pdftotext")
    result, _ = tol_report
    txt = tmp_path / "r.txt"
    subprocess.run(["pdftotext", "-layout", result["pdf"], str(txt)], check=True, timeout=60)
    pages = txt.read_text().split("\f")
    n = result["pdf_pages"]
    first = pages[0]
    for field in ("Joint 3 reducer", "SRD-12 ratio 6", "A. Engineer", "2026-12-15", "Results summary"):
        assert field in first
    assert re.search(r"Revision\s+C", first)
    for k, page in enumerate(pages[:n], start=1):
        assert f"page {k} of {n}" in page
        if k > 1:
            assert "Joint 3 reducer · SRD-12 ratio 6" in page  # running header
    assert "β0" in pages[1] or "β0" in "".join(pages)  # the Greek symbols survive (DejaVu Sans, not Helvetica)


def test_requirements_limits_and_yield(tol_report):
    from swingdrive.analysis.tolerance import monte_carlo
    from swingdrive.config import errors_from_table, tolerances_from_table
    from swingdrive.te import transmission_error

    result, _ = tol_report
    cfg = loads_config(TOL_CONFIG)
    rows = {r["requirement"]: r for r in result["summary"]}
    te = rows["TE peak-to-peak, all errors (linear, loaded)"]
    res = transmission_error(cfg.design, errors_from_table(cfg.errors, cfg.design), step_deg=NO_PAPER.step_deg)
    p2p = np.degrees(res.peak_to_peak()) * 3600
    assert te["limit"] == "≤ 60 arcsec" and te["value"] == f"{num(p2p)} arcsec"
    assert te["status"] == ("PASS" if p2p <= 60 else "FAIL")
    y = rows["Share of toleranced drives with TE peak-to-peak ≤ 60 arcsec"]
    mc = monte_carlo(cfg.design, tolerances_from_table(cfg.tolerances, cfg.design), samples=2000, seed=0,
                     spec_rad=np.radians(60 / 3600))
    assert y["value"].startswith(num(100 * mc.summary()["yield"]) + " %")
    # performance rows come before the design rules
    assert list(rows).index(te["requirement"]) < list(rows).index("Design: contact coverage (forward torque)")


def test_a_failed_limit_fails_the_summary(tmp_path):
    cfg = loads_config("[errors]\nrod_length = 0.006\n[report]\nte_peak_to_peak_limit_arcsec = 1e-3\n")
    out = tmp_path / "r.html"
    result = build_report(cfg, out, options=NO_PAPER)
    rows = {r["requirement"]: r for r in result["summary"]}
    assert rows["TE peak-to-peak, all errors (linear, loaded)"]["status"] == "FAIL"
    assert "Overall: FAIL" in _section(out.read_text(), "summary")


def test_one_tooth_drive_fails_coverage_in_the_report(tmp_path):
    result = build_report(loads_config("[design]\nring_teeth = 3\n"), tmp_path / "r.html", options=NO_PAPER)
    rows = {r["requirement"]: r for r in result["summary"]}
    assert rows["Design: contact coverage (forward torque)"]["status"] == "FAIL"
    # no loaded equilibrium exists where no tooth carries: the section says so instead of showing NaN
    assert any("Loaded drive omitted: the design fails contact coverage" in n for n in result["omitted"])


def test_tolerance_and_sensitivity_sections(tol_report):
    from swingdrive.analysis.sensitivity import sobol_indices

    result, html = tol_report
    cfg = loads_config(TOL_CONFIG)
    assert "2000 assemblies" in _section(html, "tolerance")
    assert "tolerance" in result["sections"] and "sensitivity" in result["sections"]
    sec = _section(html, "sensitivity")
    assert sec.count("<figure>") == 1
    res = sobol_indices(cfg.design, cfg.tolerance_spec(), samples=1024, seed=0)  # the report's settings
    for _g, s1 in zip(res.groups, res.S1):
        shown = "0" if abs(s1) < 1e-6 else num(s1, 3)
        assert f"<td class=\"num\">{shown} ±" in sec


def test_sensitivity_needs_two_groups(tmp_path):
    cfg = loads_config("[tolerances]\nrod_length = {tolerance = 0.006}\n")
    result = build_report(cfg, tmp_path / "r.html", options=ReportOptions(step_deg=4.0, samples=200, paper_section=False))
    assert any("at least two toleranced error groups" in n for n in result["omitted"])


def test_rig_section(tmp_path):
    from swingdrive.design import Design
    from swingdrive.rig.synth import VirtualRig, write_recording
    from swingdrive.rig.virtual import simulate_config
    from swingdrive.te import paper_errors

    d = Design()
    rec = write_recording(tmp_path / "rec.csv", simulate_config(d, paper_errors(d), VirtualRig(duration_s=1.0, sample_rate_hz=5000),
                                                                 model="linear"))
    out = tmp_path / "r.html"
    result = build_report(None, out, recording=rec, options=NO_PAPER)
    sec = _section(out.read_text(), "rig")
    assert "rig" in result["sections"]
    assert "Measured against the model" in sec and sec.count("<figure>") == 2
    rig = [r for r in result["summary"] if r["requirement"].startswith("Rig: ")]
    assert rig and rig[0]["limit"].startswith("≤ 72 arcsec")  # Wei 2020 sect. 6: 0.02 deg, TE in arcsec throughout
    assert re.search(r"<td>measured peak-to-peak</td><td class=\"num\">[0-9.]+ arcsec</td>", sec)


def test_bad_inputs_are_messages(tmp_path):
    with pytest.raises(ConfigError, match=r"out=.*the folder .* does not exist"):
        build_report(None, tmp_path / "nowhere" / "r.html")
    with pytest.raises(ConfigError, match=r"is a directory"):
        build_report(None, tmp_path)
    with pytest.raises(ConfigError, match=r"recording=.*no such file"):
        build_report(None, tmp_path / "r.html", recording=tmp_path / "missing.csv")
    bad = loads_config("[tolerances]\nrod_length = {tolerance = -1}\n")
    with pytest.raises(ConfigError, match=r"\[tolerances\]\.rod_length"):
        build_report(bad, tmp_path / "r.html", options=NO_PAPER)


@pytest.mark.parametrize("table, message", [
    ("[report]\nauthr = 'x'\n", r"\[report\]: unknown key 'authr' \(did you mean 'author'\?\)"),
    ("[report]\nte_peak_to_peak_limit_arcsec = -5\n", r"\[report\]\.te_peak_to_peak_limit_arcsec=-5 arcsec: must be positive"),
    ("[report]\nyield_percent = 100\n", r"\[report\]\.yield_percent=100: must lie strictly between 0 and 100"),
    ("[report]\nproject = 3\n", r"\[report\]\.project=3: must be a text string"),
])
def test_bad_report_table(tmp_path, capsys, table, message):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(table)
    assert main(["report", str(cfg), "--out", str(tmp_path / "r.html")]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err), err
    assert len(err.strip().splitlines()) == 1


def test_cli_report(tmp_path, capsys):
    import json

    cfg = tmp_path / "drive.toml"
    cfg.write_text("[design]\nswing_coefficient = 0.16\n[report]\nproject = 'from file'\n")
    out = tmp_path / "drive.html"
    assert main(["report", str(cfg), "--out", str(out), "--step-deg", "4", "--project", "from CLI", "--revision", "D",
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["html"] == str(out) and data["sections"][0] == "summary"
    html = out.read_text()
    assert "drive.toml" in html
    block = html.split("</header>")[0]
    assert "from CLI" in block and "from file" not in block and "<dd>D</dd>" in block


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


def test_cli_te_table_shows_values_below_the_resolution_as_zero(tmp_path, capsys):
    """--json keeps the library's raw number (a 1e-12 mm error: ~4e-9 arcsec), the table prints 0 and states
    the resolution."""
    import json

    cfg = tmp_path / "tiny.toml"
    cfg.write_text("[errors]\nrod_length = 1e-12\n")
    assert main(["te", str(cfg), "--combine", "rigid", "--step-deg", "2", "--json"]) == 0
    raw = json.loads(capsys.readouterr().out)
    vals = [abs(p["te_arcsec"]) for p in raw["points"] if p["te_arcsec"] is not None]
    assert 0 < max(vals) < 1e-6
    assert main(["te", str(cfg), "--combine", "rigid", "--step-deg", "2"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"peak-to-peak\s+0\.000\s", out) and re.search(r"max \|TE\|\s+0\.000\s", out)
    assert "model's resolution" in out


def test_a_report_leaves_no_figure_open_and_the_callers_figures_alone(tmp_path, monkeypatch):
    # each figure is rendered to PNG when its block is made and closed then: a report never holds its
    # figures open together (Matplotlib warns above 20, each keeps its memory), and a notebook's own
    # figure stays open
    import matplotlib.pyplot as plt

    from swingdrive.report import figures as F

    open_at_render = []
    render = F.png_bytes

    def counting(fig, dpi=F.FIGURE_DPI):
        open_at_render.append(len(plt.get_fignums()))
        return render(fig, dpi)

    monkeypatch.setattr(F, "png_bytes", counting)
    plt.close("all")
    mine = plt.figure()
    result = build_report(None, tmp_path / "r.html", options=FAST)
    assert len(open_at_render) == result["figures"] > 10
    assert max(open_at_render) <= 3  # the caller's, the one being rendered, at most one being drawn
    assert plt.get_fignums() == [mine.number]
    plt.close(mine)
