"""End-to-end tests of the web app in a real browser: headless Chromium driven by Playwright.

The app runs under uvicorn in a thread on a free loopback port; the page is used as a user would:
edit a field, watch the plot change, make a mistake, run and cancel a study, download a DXF.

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


@pytest.fixture
def page(browser, server):
    ctx = browser.new_context(viewport={"width": 1500, "height": 1100}, accept_downloads=True)
    pg = ctx.new_page()
    pg.set_default_timeout(TIMEOUT_MS)
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(server + "/")
    wait_up_to_date(pg)
    yield pg
    ctx.close()
    assert not errors, f"JavaScript errors on the page: {errors}"


def wait_up_to_date(pg):
    pg.wait_for_function("document.querySelector('#status').textContent === 'up to date'")


def combined_curve(pg) -> str:
    return pg.get_attribute('#te-chart path.curve[data-name="combined"]', "d")


def test_page_loads_and_draws(page, tmp_path):
    assert page.title().startswith("swingdrive")
    assert page.locator("#drive circle.roller").count() == 10  # Zb = Zk - Zh = 10 movable teeth
    assert page.locator("#te-chart path.curve").count() == 7  # six error groups + combined
    assert len(combined_curve(page)) > 1000
    assert page.locator("#te-table tbody tr").count() == 7
    assert "No undercut" in page.inner_text("#warnings")
    shot = tmp_path / "page.png"
    page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 10_000


def test_changing_a_parameter_changes_the_plot(page):
    before = combined_curve(page)
    before_row = page.inner_text("#te-table tbody tr:last-child")
    page.fill('[name="design.swing_coefficient"]', "0.15")
    page.wait_for_function("(d) => { const p = document.querySelector('#te-chart path.curve[data-name=combined]');"
                           " return p && p.getAttribute('d') !== d; }", arg=before)
    wait_up_to_date(page)
    assert combined_curve(page) != before
    assert page.inner_text("#te-table tbody tr:last-child") != before_row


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


def test_animation_turns_the_drive(page):
    label = page.inner_text("#angle-label")
    page.click("#play")
    page.wait_for_function("(l) => document.querySelector('#angle-label').textContent !== l", arg=label)
    page.click("#play")
    assert page.get_attribute("#wg", "transform") != "rotate(0)"


def test_small_study_runs_and_a_large_one_cancels(page):
    page.fill('[name="options.samples"]', "1000")
    page.click("#study-run")
    page.wait_for_function("document.querySelector('#study-status').textContent.startsWith('done')")
    assert page.inner_text("#study-status").startswith("done: 1000 / 1000")
    assert page.locator("#study-chart rect.bar").count() == 40
    assert page.locator("#study-table tbody tr").count() == 4
    page.fill('[name="options.samples"]', "2000000")
    page.click("#study-run")
    page.wait_for_function("document.querySelector('#study-progress').value > 0")
    page.click("#study-cancel")
    page.wait_for_function("document.querySelector('#study-status').textContent.startsWith('cancelled')")
    assert not page.is_disabled("#study-run")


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


def test_rig_upload_draws_the_comparison(page, tmp_path):
    from swingdrive.design import Design
    from swingdrive.rig.synth import VirtualRig, write_recording
    from swingdrive.rig.virtual import simulate_config
    from swingdrive.te import paper_errors

    d = Design()
    rec = write_recording(tmp_path / "run1.csv", simulate_config(d, paper_errors(d), VirtualRig(duration_s=1.0, sample_rate_hz=5000),
                                                                  model="linear"))
    page.click("#rig-upload")  # no file chosen yet: a message, no request
    sync_api.expect(page.locator('[data-error-for="rig.file"]')).to_contain_text("choose a recording file")
    page.set_input_files("#rig-file", str(rec))
    page.click("#rig-upload")
    page.wait_for_selector('#rig-chart path.curve[data-name="model"]')
    assert page.locator("#rig-chart path.curve").count() == 2
    assert "run1.csv" in page.inner_text("#rig-table")
    sync_api.expect(page.locator('[data-error-for="rig.file"]')).to_be_empty()
    page.screenshot(path=str(tmp_path / "rig.png"), full_page=True)
