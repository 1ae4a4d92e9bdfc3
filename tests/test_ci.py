"""What CI runs: every test, the linter, and no browser test silently skipped.

A missing Chromium skips the browser tests on a newcomer's machine, with the reason and the command
that installs it, but fails the run under CI (``CI=true``), where a skip would hide that the web
page was never tested.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _pytest_browser_module(**env):
    environ = {k: v for k, v in os.environ.items() if k != "CI"}
    environ.update({"PYTHONPATH": str(ROOT / "src"), "SWINGDRIVE_CHROMIUM": "/nonexistent/chromium",
                    "COLUMNS": "400", **env})  # wide: pytest cuts the skip line to the terminal width
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider",
                           str(ROOT / "tests" / "test_web_browser.py")],
                          capture_output=True, text=True, env=environ, cwd=ROOT, timeout=300)


def test_without_chromium_a_local_run_skips_the_browser_tests_and_says_how_to_install():
    out = _pytest_browser_module()
    # 5 = "no tests ran": this module alone is all skipped; within the whole suite the run passes (0)
    assert out.returncode in (0, 5), out.stdout[-2000:]
    assert "skipped" in out.stdout and "apt-get install chromium" in out.stdout, out.stdout[-2000:]


def test_without_chromium_a_ci_run_fails():
    out = _pytest_browser_module(CI="true")
    assert out.returncode != 0
    assert "CI must run them" in out.stdout, out.stdout[-2000:]


def test_ruff_passes_with_the_projects_rules():
    ruff = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
    if not Path(ruff).exists():
        pytest.fail("ruff is not installed: it is in the test extra (pip install -e '.[test]')")
    out = subprocess.run([ruff, "check", "src", "tests", "examples", "benchmarks", "tools"], capture_output=True,
                         text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stdout[-3000:]
