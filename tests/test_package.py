"""The package as a Python user meets it: the backend is the caller's, the entry points are at the top."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _python(code: str, **env) -> subprocess.CompletedProcess:
    environ = {**os.environ, "PYTHONPATH": str(ROOT / "src"), **env}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=environ, timeout=120)


def test_importing_and_drawing_keeps_the_callers_matplotlib_backend():
    # a notebook's inline backend must survive importing the report, the plots and the rig figures and
    # drawing one of them; "svg" stands for any backend the caller chose (a non-interactive one, so the
    # test runs headless)
    code = (
        "import matplotlib; matplotlib.use('svg')\n"
        "import swingdrive.report, swingdrive.report.figures, swingdrive.report.build\n"
        "import swingdrive.plot.te_plots, swingdrive.plot.tolerance_plots, swingdrive.rig.plot\n"
        "from swingdrive.plot.drawing import plot_drive\n"
        "from swingdrive import Design\n"
        "plot_drive(Design())\n"
        "print(matplotlib.get_backend())\n"
    )
    out = _python(code, MPLBACKEND="svg")
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "svg"


def test_the_cli_entry_point_picks_agg():
    # before matplotlib is imported (the CLI's normal case) and after (a caller that imported it first)
    before = _python("from swingdrive.cli.main import use_file_backend; use_file_backend()\n"
                     "import matplotlib; print(matplotlib.get_backend())", MPLBACKEND="svg")
    after = _python("import matplotlib; matplotlib.use('svg')\n"
                    "from swingdrive.cli.main import use_file_backend; use_file_backend()\n"
                    "print(matplotlib.get_backend())", MPLBACKEND="svg")
    for out in (before, after):
        assert out.returncode == 0, out.stderr[-2000:]
        assert out.stdout.strip().lower() == "agg"
