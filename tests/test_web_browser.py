"""End-to-end tests of the web app in a real browser: headless Chromium driven by Playwright.

The app runs under uvicorn in a thread on a free loopback port; the page is used as a user would:
edit a field, watch the chart change, make a mistake and see every output marked stale, read the
design checks, save and load the configuration, hover a chart, run and cancel a study, build the
report, download a DXF. The charts are Plotly.js: the tests read the traces Plotly keeps on the
chart's element (``gd.data``) and the hover layer it draws.
Edit-to-chart latencies are measured and printed (run with ``-s`` to see them), never asserted.
Playwright and uvicorn are in the test extra and imported normally. Chromium is a system package:
without it a local run skips these tests with a line saying how to install it, while under CI
(``CI`` set to true, as CI services and ``.ci/run`` do) a missing Chromium fails the run, so that CI
never passes without having run them.
"""

from __future__ import annotations

import os
import socket
import threading
import time

import pytest
from playwright import sync_api

CHROMIUM = os.environ.get("SWINGDRIVE_CHROMIUM", "/usr/bin/chromium")  # the variable: another install, or a test of the skip
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"]

pytestmark = pytest.mark.browser
IN_CI = os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")

if not os.path.exists(CHROMIUM):
    _why = (f"{CHROMIUM} not found: the browser tests need headless Chromium "
            f"(Debian/Ubuntu: sudo apt-get install chromium chromium-driver)")
    if IN_CI:
        pytest.fail(f"{_why}; CI must run them", pytrace=False)
    pytest.skip(_why, allow_module_level=True)

TIMEOUT_MS = 15_000  # generous for a loaded CI machine; a healthy run takes well under a second per step


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server():
    import uvicorn

    from swingdrive.web.app import create_app

    port = _free_port()
    srv = uvicorn.Server(uvicorn.Config(create_app(), host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    t0 = time.monotonic()
    while not srv.started:
        if time.monotonic() - t0 > 10 or not thread.is_alive():
            pytest.fail("uvicorn did not start")
        time.sleep(0.02)
    yield f"http://127.0.0.1:{port}"
    srv.should_exit = True
    thread.join(timeout=10)


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def context(browser):
    """One browser context for the module: its HTTP cache keeps plotly.min.js (4.6 MB) after the first page."""
    ctx = browser.new_context(viewport={"width": 1500, "height": 1100}, accept_downloads=True)
    yield ctx
    ctx.close()


@pytest.fixture
def page(context, server):
    pg = context.new_page()
    pg.set_default_timeout(TIMEOUT_MS)
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(server + "/")
    wait_up_to_date(pg)
    yield pg
    pg.close()
    assert not errors, f"JavaScript errors on the page: {errors}"


def wait_up_to_date(pg):
    pg.wait_for_function("document.querySelector('#status').textContent === 'up to date'")


def edit(pg, name, value):
    """Type ``value`` into the field ``name`` and wait until the page has redrawn the TE with it."""
    pg.evaluate("document.body.dataset.teUpdatedAt = ''")
    pg.fill(f'[name="{name}"]', value)
    pg.wait_for_function("document.body.dataset.teUpdatedAt !== ''")
    wait_up_to_date(pg)


def click_and_update(pg, selector):
    pg.evaluate("document.body.dataset.teUpdatedAt = ''")
    pg.click(selector)
    pg.wait_for_function("document.body.dataset.teUpdatedAt !== ''")
    wait_up_to_date(pg)


def traces(pg, chart="#te-chart") -> list:
    """Names (``meta``: the error group) of the Plotly traces of a chart."""
    return pg.evaluate(f"(document.querySelector('{chart}').data || []).map(t => t.meta || t.name)")


def combined_curve(pg) -> list:
    return pg.evaluate("(() => { const t = (document.querySelector('#te-chart').data || []).find(t => t.meta === 'combined');"
                       " return t ? Array.from(t.y) : null; })()")


def test_page_loads_and_draws(page, tmp_path):
    assert page.title().startswith("swingdrive")
    assert page.locator("#drive circle.roller").count() == 10  # Zb = Zk - Zh = 10 movable teeth
    assert traces(page) == ["wg_profile", "wg_eccentricity", "rod_eccentricity", "rod_length", "ring_eccentricity",
                            "ring_profile", "combined"]  # six error groups + combined
    assert len(combined_curve(page)) == 2160  # one ring revolution at 1 deg of WG: 360 x 6
    assert page.locator("#te-table tbody tr").count() == 7
    # the legend's names are the table's names
    legend = page.evaluate("document.querySelector('#te-chart').data.map(t => t.name.split(' (0:')[0])")
    table = [r.split("\t")[0] for r in page.locator("#te-table tbody tr").all_inner_texts()]
    assert legend == table
    assert page.locator("#te-chart .legendtoggle").count() == 7  # every series can be switched off
    assert page.evaluate("document.querySelector('#spectrum-chart').data[1].x.length") > 0  # orders present
    shot = tmp_path / "page.png"
    page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 10_000


def test_plotly_is_served_locally(page, server):
    import urllib.request

    srcs = page.evaluate("Array.from(document.scripts).map(s => s.src)")
    assert server + "/vendor/plotly.min.js" in srcs
    assert all(s.startswith(server) for s in srcs if s)  # no CDN: the page works offline
    with urllib.request.urlopen(server + "/vendor/plotly.min.js") as r:
        assert r.status == 200 and b"plotly" in r.read(2000).lower()


def test_changing_a_parameter_changes_the_plot(page):
    before = combined_curve(page)
    before_row = page.inner_text("#te-table tbody tr:last-child")
    edit(page, "design.swing_coefficient", "0.15")
    assert combined_curve(page) != before
    assert page.inner_text("#te-table tbody tr:last-child") != before_row


def test_mean_offset_is_reported_apart_from_peak_to_peak(page):
    # a rod-length error alone mostly shifts the output (Wei 2020 Fig. 6d): mean offset >> peak-to-peak
    click_and_update(page, "#errors-zero")
    edit(page, "errors.rod_length", "0.006")
    cells = page.locator("#te-table tbody tr:first-child td").all_inner_texts()
    mean, p2p, max_abs = (float(c) for c in cells[1:4])
    assert abs(mean) > 10 * p2p  # the table shows what the chart shows: a constant lag, little variation
    assert abs(abs(mean) - max_abs) <= p2p  # max |TE| lies within one peak-to-peak of the mean offset


def test_values_below_resolution_show_as_zero(page):
    # a femtometre of rod-length error on one tooth: ~4e-9 arcsec, below what the model resolves: shown as 0
    page.select_option('[name="options.combine"]', "single")  # kinematic TE: no elastic wind-up
    click_and_update(page, "#errors-zero")
    edit(page, "errors.rod_length", "1e-12")
    row = page.locator("#te-table tbody tr:first-child td").all_inner_texts()
    assert row[1:] == ["0", "0", "0", "0"]
    assert "below resolution" in page.evaluate("document.querySelector('#te-chart').data[0].name")
    assert "are shown as 0" in page.inner_text("#te-resolution")


def test_validation_error_shows_next_to_the_field_and_clears(page):
    page.fill('[name="design.roller_radius"]', "abc")
    slot = page.locator('[data-error-for="design.roller_radius"]')
    sync_api.expect(slot).to_contain_text("roller_radius='abc': must be a number")
    assert "invalid" in page.get_attribute('[name="design.roller_radius"]', "class")
    assert page.locator("#global-error").is_hidden()
    page.fill('[name="design.roller_radius"]', "30")
    sync_api.expect(slot).to_contain_text("the roller would not fit")
    page.fill('[name="design.roller_radius"]', "6")  # the server kept serving: the good value is accepted
    wait_up_to_date(page)
    sync_api.expect(slot).to_be_empty()


def test_bad_input_marks_every_output_stale_until_a_valid_result(page):
    outputs = ["#drive-panel", "#checks-panel", "#te-panel"]
    for o in outputs:
        assert "stale" not in page.get_attribute(o, "class")
    page.fill('[name="design.roller_radius"]', "abc")
    page.wait_for_function("document.querySelector('#status').textContent === 'input needs attention'")
    for o in outputs:
        assert "stale" in page.get_attribute(o, "class"), o
    # the checks are withdrawn, not left green
    assert page.locator("#checks td.status.pass").count() == 0
    assert page.locator("#checks td.status.unknown").count() > 0
    edit(page, "design.roller_radius", "6")
    for o in outputs:
        assert "stale" not in page.get_attribute(o, "class"), o
    assert page.locator("#checks td.status.pass").count() > 0


def test_study_result_goes_stale_when_its_inputs_change(page):
    page.fill('[name="options.samples"]', "500")
    page.click("#study-run")
    page.wait_for_function("document.querySelector('#study-status').textContent.startsWith('done')")
    assert "stale" not in page.get_attribute("#study-panel", "class")
    page.fill('[name="tolerances.rod_length.tolerance"]', "0.003")
    assert "stale" in page.get_attribute("#study-panel", "class")
    page.fill('[name="tolerances.rod_length.tolerance"]', "0.006")  # back to what the study was run for
    assert "stale" not in page.get_attribute("#study-panel", "class")


def test_design_checks_show_pass_warn_fail(page, tmp_path):
    assert page.locator("#checks tbody tr").count() >= 3
    assert page.locator("#checks tr[data-status=fail]").count() == 0  # the paper's drive passes
    # 3 ring teeth, 2 lobes: one movable tooth (issue 13): it cannot carry torque at every angle
    edit(page, "design.ring_teeth", "3")
    fails = page.locator("#checks tr[data-status=fail]").all_inner_texts()
    assert any("coverage" in f for f in fails), fails
    assert "Overall: fail" in page.inner_text("#checks-source")
    page.screenshot(path=str(tmp_path / "checks.png"), full_page=True)


def test_hover_shows_values_with_units(page):
    box = page.locator("#te-chart .nsewdrag").bounding_box()
    page.mouse.move(box["x"] + box["width"] * 0.4, box["y"] + box["height"] * 0.5)
    page.wait_for_function("document.querySelector('#te-chart .hoverlayer').textContent.includes('arcsec')")
    text = page.text_content("#te-chart .hoverlayer")
    assert "comprehensive error" in text and "°" in text  # the series names and the ring angle in degrees


def test_range_views_and_the_animation_marker(page):
    page.click("[data-range=wg]")
    rng = page.evaluate("document.querySelector('#te-chart').layout.xaxis.range")
    assert rng == pytest.approx([0.0, 60.0])  # one WG revolution of the paper drive = 360 / 6 deg of the ring
    page.click("[data-range=mesh]")
    rng = page.evaluate("document.querySelector('#te-chart').layout.xaxis.range")
    assert rng == pytest.approx([0.0, 30.0])  # one mesh period = one ring tooth pitch, 360 / 12
    # the marker moves across the range shown, as the animation does
    xs = []
    for k in (0, 90, 179):
        page.evaluate(f"(() => {{ const s = document.querySelector('#wg-angle'); s.value = {k}; s.dispatchEvent(new Event('input')); }})()")
        xs.append(page.evaluate("document.querySelector('#te-chart').layout.shapes[0].x0"))
    assert xs[0] == pytest.approx(0.0) and xs[1] == pytest.approx(15.0) and 29.0 < xs[2] < 30.0


def test_animation_turns_the_drive(page):
    label = page.inner_text("#angle-label")
    page.click("#play")
    page.wait_for_function("(l) => document.querySelector('#angle-label').textContent !== l", arg=label)
    page.click("#play")
    assert page.get_attribute("#wg", "transform") != "rotate(0)"


def test_large_error_warns_beyond_the_first_order_range(page):
    edit(page, "errors.wg_profile", "5")  # 12 % of r0 (issue 13)
    sync_api.expect(page.locator("#first-order")).to_be_visible()
    assert "exact" in page.inner_text("#first-order")
    page.click("#use-exact")
    assert page.input_value('[name="options.model"]') == "exact"


def test_save_and_load_the_configuration_round_trip(page, tmp_path):
    page.fill('[name="design.swing_coefficient"]', "0.17")
    page.fill('[name="errors.rod_length"]', "0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009, 0.010")
    edit(page, "errors.wg_profile.harmonics", "2: 0.002 @ 30; 4: 0.001")
    with page.expect_download() as info:
        page.click("#config-save")
    path = tmp_path / "saved.toml"
    info.value.save_as(str(path))
    from swingdrive.config import load_config

    cfg = load_config(path)  # the file the page writes is a valid config for the CLI
    assert cfg.design.swing_coefficient == 0.17
    assert cfg.errors["rod_length"][9] == 0.01
    assert cfg.errors["wg_profile"]["harmonics"][0] == {"order": 2, "amplitude": 0.002, "phase_deg": 30}
    page.fill('[name="design.swing_coefficient"]', "0.15")
    page.fill('[name="errors.rod_length"]', "0")
    page.set_input_files("#config-file", str(path))
    page.wait_for_function("document.querySelector('[name=\"design.swing_coefficient\"]').value === '0.17'")
    assert page.input_value('[name="errors.rod_length"]').startswith("0.001, 0.002")
    assert page.input_value('[name="errors.wg_profile.harmonics"]') == "2: 0.002 @ 30; 4: 0.001"


def test_values_the_form_cannot_show_are_kept(page, tmp_path):
    from swingdrive.config import load_config

    rods = ", ".join(f"{{magnitude = 0.00{k}, phase_deg = {10 * k}}}" for k in range(1, 11))
    src = tmp_path / "rods.toml"
    src.write_text(f"[design]\nswing_coefficient = 0.18\n[errors]\nrod_eccentricity = [{rods}]\n")
    page.set_input_files("#config-file", str(src))
    sync_api.expect(page.locator("#locked-note")).to_contain_text("errors.rod_eccentricity")
    assert page.is_disabled('[name="errors.rod_eccentricity.magnitude"]')
    wait_up_to_date(page)
    with page.expect_download() as info:
        page.click("#config-save")
    out = tmp_path / "again.toml"
    info.value.save_as(str(out))
    assert load_config(out).errors["rod_eccentricity"][9] == {"magnitude": 0.001, "phase_deg": 100}


def test_form_state_lives_in_the_url(page, context, server):
    page.fill('[name="design.swing_coefficient"]', "0.16")
    edit(page, "options.seed", "7")
    url = page.url
    assert "#" in url
    pg2 = context.new_page()
    pg2.goto(url)
    pg2.wait_for_function("document.querySelector('#status').textContent === 'up to date'")
    assert pg2.input_value('[name="design.swing_coefficient"]') == "0.16"
    assert pg2.input_value('[name="options.seed"]') == "7"
    pg2.close()


def test_small_study_runs_and_a_large_one_cancels(page):
    page.fill('[name="options.samples"]', "1000")
    page.fill('[name="options.spec"]', "40")
    page.select_option('[name="options.combine"]', "single")  # the TE chart follows one tooth ...
    page.click("#study-run")
    page.wait_for_function("document.querySelector('#study-status').textContent.startsWith('done')")
    assert page.inner_text("#study-status").startswith("done: 1000 / 1000")
    assert "loaded" in page.inner_text("#study-table caption")  # ... the study says what it ran: never silently
    assert page.evaluate("document.querySelector('#study-chart').data[0].y.length") == 40
    assert page.locator("#study-table tbody tr").count() == 4
    assert "interval" in page.inner_text("#study-table thead")
    assert page.inner_text("#study-yield").startswith("Yield ")
    page.fill('[name="options.samples"]', "2000000")
    page.click("#study-run")
    assert "/ 2000000 assemblies" in page.inner_text("#study-status")  # progress shows from the start
    page.wait_for_function("document.querySelector('#study-progress').value > 0")
    page.click("#study-cancel")
    page.wait_for_function("document.querySelector('#study-status').textContent.startsWith('cancelled')")
    assert not page.is_disabled("#study-run")
    box = page.locator("#study-status").bounding_box()
    form = page.locator("#form").bounding_box()
    assert box["x"] + box["width"] <= form["x"] + form["width"]  # the cancel message fits its panel


def test_report_uses_the_study_shown_and_shows_progress(page, tmp_path):
    page.fill('[name="options.samples"]', "300")
    page.fill('[name="options.seed"]', "5")
    page.click("#study-run")
    page.wait_for_function("document.querySelector('#study-status').textContent.startsWith('done')")
    with page.expect_download(timeout=120_000) as info:
        page.click("#download-report")
        assert page.is_disabled("#download-report")  # no second click while it builds
        assert "building the report with the study shown" in page.inner_text("#report-status")
    path = tmp_path / "report.html"
    info.value.save_as(str(path))
    html = path.read_text()
    assert "300 assemblies, seed 5" in html  # the study on the page, not the old fixed 5000
    page.wait_for_function("!document.querySelector('#download-report').disabled")
    assert "report written" in page.inner_text("#report-status")


def test_study_validation_error(page):
    page.fill('[name="tolerances.rod_length.tolerance"]', "-1")
    page.click("#study-run")
    sync_api.expect(page.locator('[data-error-for="tolerances.rod_length"]')).to_contain_text("[tolerances].rod_length")


def test_download_dxf(page, tmp_path):
    import ezdxf

    with page.expect_download() as info:
        page.click("#download-dxf")
    dl = info.value
    assert dl.suggested_filename == "swingdrive_profiles.dxf"
    path = tmp_path / dl.suggested_filename
    dl.save_as(str(path))
    layers = {e.dxf.layer for e in ezdxf.readfile(path).modelspace().query("LWPOLYLINE")}
    assert layers == {"WG", "RING"}


def test_download_error_shows_a_message(page):
    page.fill('[name="design.swing_coefficient"]', "0.26")  # undercut ring: no manufacturable profile
    page.wait_for_function("document.querySelector('#status').textContent !== 'computing...'")
    page.click("#download-dxf")
    sync_api.expect(page.locator('[data-error-for="design.swing_coefficient"]')).to_contain_text("undercut")


def _recording(tmp_path, name="run1.csv"):
    from swingdrive.design import Design
    from swingdrive.rig.synth import VirtualRig, write_recording
    from swingdrive.rig.virtual import simulate_config
    from swingdrive.te import paper_errors

    d = Design()
    return write_recording(tmp_path / name, simulate_config(d, paper_errors(d), VirtualRig(duration_s=1.0, sample_rate_hz=5000),
                                                            model="linear"))


def test_rig_upload_draws_the_comparison(page, tmp_path):
    rec = _recording(tmp_path)
    page.click("#rig-upload")  # no file chosen yet: a message, no request
    sync_api.expect(page.locator('[data-error-for="rig.file"]')).to_contain_text("choose a recording file")
    page.set_input_files("#rig-file", str(rec))
    page.click("#rig-upload")
    page.wait_for_function("traces => (document.querySelector('#rig-chart').data || []).length === 2", arg=None)
    assert traces(page, "#rig-chart") == ["rig", "model"]
    assert "run1.csv" in page.inner_text("#rig-table")
    sync_api.expect(page.locator('[data-error-for="rig.file"]')).to_be_empty()
    page.screenshot(path=str(tmp_path / "rig.png"), full_page=True)


def test_rig_column_errors_name_the_page_controls(page, tmp_path):
    import csv

    rec = _recording(tmp_path)
    renamed = tmp_path / "renamed.csv"
    with open(rec) as src, open(renamed, "w", newline="") as dst:
        rows = list(csv.reader(src))
        rows[0] = ["t", "in", "out"] + rows[0][3:]
        csv.writer(dst).writerows(rows)
    page.set_input_files("#rig-file", str(renamed))
    page.click("#rig-upload")
    slot = page.locator('[data-error-for="rig.mapping"]')
    sync_api.expect(slot).to_contain_text("missing column")
    assert "--" not in slot.inner_text()  # no CLI flag: the page's own boxes
    assert "box" in slot.inner_text()
    page.fill('[name="rig.time_col"]', "t")
    page.fill('[name="rig.input_col"]', "in")
    page.fill('[name="rig.output_col"]', "out")
    page.click("#rig-upload")
    page.wait_for_function("(document.querySelector('#rig-chart').data || []).length === 2")
    sync_api.expect(slot).to_be_empty()


def test_paper_figures_tab(page):
    page.click("[data-tab=tab-paper]")
    page.click("#paper-run")
    page.wait_for_function("document.querySelectorAll('#paper-charts .js-plotly-plot').length === 7")
    # the rod-length figure carries the paper's stated 0.037 deg = 133.2 arcsec (Wei 2020, sect. 5)
    ys = page.evaluate("Array.from(document.querySelectorAll('#paper-charts .js-plotly-plot')).map(g => (g.layout.shapes || []).map(s => s.y0))")
    assert [pytest.approx(133.2), pytest.approx(-133.2)] in ys


def test_loaded_drive_tab(page):
    if page.is_hidden("#tab-load-button"):
        pytest.skip("swingdrive.load is not installed")
    page.click("[data-tab=tab-load]")
    page.click("[data-tab=tab-te]")
    page.click("#errors-zero")
    wait_up_to_date(page)
    page.fill('[name="load.rated_torque"]', "40")
    page.click("#load-run")
    page.wait_for_selector("#load-table tbody tr")
    assert len(traces(page, "#load-share")) == 10  # the force of every tooth over the revolution
    assert any("allowable" in t for t in traces(page, "#load-pressure"))
    assert page.evaluate("document.querySelector('#load-curve').data[0].x.length") > 10


def _latency(pg, field, value, repeats=3):
    """ms from an edit to the TE chart drawn with its result (the page's debounce included)."""
    out = []
    for k in range(repeats):
        v = value(k)
        pg.evaluate("document.body.dataset.teUpdatedAt = ''")
        t0 = pg.evaluate(f"(() => {{ const e = document.querySelector('[name=\"{field}\"]'); e.value = '{v}';"
                         " const t = performance.now(); e.dispatchEvent(new Event('input')); return t; })()")
        pg.wait_for_function("document.body.dataset.teUpdatedAt !== ''")
        out.append(float(pg.evaluate("+document.body.dataset.teUpdatedAt")) - t0)
        wait_up_to_date(pg)
    print(f"\n  last update: {pg.evaluate('document.body.dataset.teTiming')}")
    return out


def test_edit_to_chart_latency_is_measured(page):
    lin = _latency(page, "errors.rod_length", lambda k: f"0.00{k + 4}")
    page.select_option('[name="options.model"]', "exact")
    wait_up_to_date(page)
    ex = _latency(page, "errors.rod_length", lambda k: f"0.00{k + 4}")
    print(f"\nedit -> updated TE chart: linear {min(lin):.0f} ms (median {sorted(lin)[1]:.0f}), "
          f"exact {min(ex):.0f} ms (median {sorted(ex)[1]:.0f}); targets 300 ms and 1000 ms")
    assert all(x > 0 for x in lin + ex)


def test_design_exploration_sweep_and_pareto_click_loads_the_design(page):
    page.click("#tab-explore-button")
    page.fill('[name="explore.p1.n"]', "6")
    page.click("#sweep-run")
    page.wait_for_function("document.querySelector('#sweep-status').textContent.includes('6 points')")
    names = traces(page, "#sweep-chart")
    assert "outer_diameter [mm]" in names and "min_transmission_angle [deg]" in names
    ys = page.evaluate("document.querySelector('#sweep-chart').data[0].y")
    assert len(ys) == 6
    # a two-parameter sweep is a heat map with the validity boundary as a contour
    page.select_option('[name="explore.p2.name"]', "roller_radius")
    page.fill('[name="explore.p2.n"]', "4")
    page.click("#sweep-run")
    page.wait_for_function("document.querySelector('#sweep-status').textContent.includes('24 points')")
    kinds = page.evaluate("document.querySelector('#sweep-chart').data.map(t => t.type)")
    assert kinds == ["heatmap", "contour"]
    # a bad control: the message next to it
    page.fill('[name="explore.p1.n"]', "1")
    page.click("#sweep-run")
    page.wait_for_function("document.querySelector('[data-error-for=\"explore.p1\"]').textContent.includes('explore.p1.n')")
    # a tiny search, then a click on a front point loads its design into the form
    page.fill('[name="explore.population"]', "8")
    page.fill('[name="explore.generations"]', "2")
    page.click("#pareto-run")
    page.wait_for_function("document.querySelector('#pareto-status').textContent.includes('designs on the front')",
                           timeout=60_000)
    before = page.evaluate("Object.fromEntries([...document.querySelectorAll('[name^=\"design.\"]')].map(e => [e.name, e.value]))")
    target = page.evaluate("""(() => {
        const gd = document.querySelector('#pareto-chart');
        const t = gd.data[0], xa = gd._fullLayout.xaxis, ya = gd._fullLayout.yaxis;
        const r = gd.getBoundingClientRect();
        return t.x.map((x, i) => ({i, px: r.left + xa._offset + xa.l2p(x), py: r.top + ya._offset + ya.l2p(t.y[i]),
                                   id: t.customdata[i][0]}));
    })()""")
    rows = page.evaluate("Array.from(document.querySelectorAll('#pareto-table tbody tr')).map(r => r.innerText)")
    assert len(rows) == len(target)
    changed = False
    for pt in target:  # click each point until one whose design differs from the form's (the paper's drive)
        page.mouse.click(pt["px"], pt["py"])
        page.wait_for_function(f"document.querySelector('#status').textContent.includes('design {pt['id']} of the Pareto front') || document.querySelector('#status').textContent === 'up to date'")
        after = page.evaluate("Object.fromEntries([...document.querySelectorAll('[name^=\"design.\"]')].map(e => [e.name, e.value]))")
        if after != before:
            changed = True
            break
    assert changed, "clicking the front's points never changed the form"
    wait_up_to_date(page)  # the edit recomputes the outputs like any other
    assert page.locator("#sweep-panel.stale").count() == 1  # the sweep was for the previous design
