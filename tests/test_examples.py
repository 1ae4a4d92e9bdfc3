"""The gallery runs: every script in examples/ in its quick mode, so the examples cannot rot (STYLE.md).

Each script is run as a user runs it (its own process, the current folder a fresh one) with the
non-interactive Agg backend, and must exit cleanly and write the files it says it wrote.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))


def test_there_are_examples():
    assert len(EXAMPLES) >= 5


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs_and_writes_its_figures(script, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "MPLBACKEND": "Agg"}
    out = subprocess.run([sys.executable, str(script), "--quick"], capture_output=True, text=True, cwd=tmp_path,
                         env=env, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    wrote = re.search(r"^wrote (.+)$", out.stdout, re.M)
    assert wrote, out.stdout
    for name in wrote.group(1).split(", "):
        path = tmp_path / name.strip()
        assert path.is_file() and path.stat().st_size > 1000, name  # a real figure, not an empty file
