"""The package as a Python user meets it: the backend is the caller's, the entry points are at the top."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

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
        "import swingdrive.plot.load_plots, swingdrive.plot.explore_plots, swingdrive.rig.plot_tests\n"
        "from swingdrive.plot.drawing import plot_drive\n"
        "from swingdrive import Design\n"
        "plot_drive(Design())\n"
        "print(matplotlib.get_backend())\n"
    )
    out = _python(code, MPLBACKEND="svg")
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "svg"


def test_only_the_cli_picks_a_matplotlib_backend():
    # read from the source, so that a module no test imports cannot call matplotlib.use unseen
    import ast

    offenders = []
    for path in sorted((ROOT / "src" / "swingdrive").rglob("*.py")):
        if path.parent.name == "cli":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "use" \
                    and isinstance(node.func.value, ast.Name) and node.func.value.id in ("matplotlib", "mpl"):
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not offenders, offenders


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


# --- shared pieces, defined once --------------------------------------------------------------------

def test_angle_constants_are_the_closed_forms():
    import math

    from swingdrive import constants as C

    # 1 rad = 180/pi deg = 648000/pi arcsec (definition of the arc-second); exact to double rounding
    assert C.ARCSEC_PER_RAD == pytest.approx(648000.0 / math.pi, rel=1e-15)
    assert C.ARCSEC_PER_RAD * C.RAD_PER_ARCSEC == pytest.approx(1.0, rel=1e-15)
    assert C.ARCSEC_PER_DEG * C.DEG_PER_ARCSEC == 1.0


def test_no_module_defines_its_own_arcsec_factor_or_model_list():
    # one definition each (swingdrive.constants): a second one is how "ARCSEC" came to mean three things
    import ast

    own = {"ARCSEC", "ARCSEC_PER_DEG", "ARCSEC_PER_RAD", "RAD_PER_ARCSEC", "DEG_PER_ARCSEC", "MODELS", "COMBINES"}
    found = []
    for path in (ROOT / "src" / "swingdrive").rglob("*.py"):
        if path.name == "constants.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Assign):
                found += [f"{path.name}:{t.id}" for t in node.targets if isinstance(t, ast.Name) and t.id in own]
    assert found == []


def test_the_papers_error_table_parses_to_the_papers_error_set():
    import numpy as np

    from swingdrive import Design
    from swingdrive.config import errors_from_table, paper_error_table
    from swingdrive.te import paper_errors

    d = Design()
    e = paper_errors(d)
    # Wei 2020, sect. 5: every error 0.006 mm, every eccentricity at phase pi/3
    assert np.allclose(e.wg_ecc, 0.006 * np.array([0.5, np.sqrt(3) / 2]), rtol=0, atol=1e-15)
    assert np.all(e.rod_length == 0.006) and e.ring_form == 0.006 and e.wg_profile.constant == 0.006
    assert np.array_equal(errors_from_table(paper_error_table(), d).to_vector(), e.to_vector())


@pytest.mark.parametrize("value, real, integer", [
    (1, True, True), (1.5, True, False), (2.0, True, False), (True, False, False), (False, False, False),
    ("1", False, False), (None, False, False), (float("nan"), True, False),
])
def test_number_checks_refuse_bools_and_text(value, real, integer):
    import numpy as np

    from swingdrive.validation import is_integer, is_real

    assert is_real(value) is real and is_integer(value) is integer
    if real and not isinstance(value, bool):  # NumPy scalars are numbers like the built-in ones
        assert is_real(np.float64(value)) and is_integer(np.int64(1))


def test_check_choice_names_the_parameter_and_the_choices():
    from swingdrive.exceptions import ConfigError
    from swingdrive.validation import check_choice

    assert check_choice("model", "exact", ("paper", "exact")) == "exact"
    with pytest.raises(ConfigError, match=r"^model='exakt': choose one of paper, exact$"):
        check_choice("model", "exakt", ("paper", "exact"))


# --- the README's Python section ---------------------------------------------------------------------

def _readme_python_block() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("\n## Python\n", 1)[1].split("\n## ", 1)[0]
    return section.split("```python\n", 1)[1].split("```", 1)[0]


def test_readme_python_section_runs_as_written(tmp_path):
    # the README's code is what a notebook user copies: it must run, and print the three figures it promises
    code = _readme_python_block()
    environ = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "MPLBACKEND": "Agg"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=environ, cwd=tmp_path,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    lines = out.stdout.splitlines()
    assert len(lines) == 3 and lines[0].startswith("TE peak-to-peak") and "arcsec" in lines[2], out.stdout
    assert (tmp_path / "run.parquet").is_file()


def test_package_top_exposes_the_entry_points_lazily():
    # the names a notebook user looks for are at the top, and importing the package does not load SciPy,
    # Matplotlib or the analyses (the CLI's start-up time rests on it)
    out = _python(
        "import sys, swingdrive as sd\n"
        "heavy = [m for m in ('scipy', 'matplotlib', 'swingdrive.te', 'swingdrive.analysis.tolerance') if m in sys.modules]\n"
        "names = ['Design', 'load_config', 'transmission_error', 'monte_carlo', 'analyze_file', 'compare_with_model',\n"
        "         'identify_errors', 'sobol_indices', 'allocate', 'build_report']\n"
        "missing = [n for n in names if n not in dir(sd) or not callable(getattr(sd, n))]\n"
        "print(heavy, missing)\n")
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "[] []"


def test_reading_a_config_loads_no_plotting_and_no_file_format_library():
    # every command reads its config first: the config layer must not pull in Matplotlib or pyarrow
    # (~40 MiB and a second of start-up; only the rig commands and a [rig] table need them)
    out = _python(
        "import sys, swingdrive.config as c\n"
        "c.validate_config(c.loads_config('[design]\\nring_teeth = 12\\n[errors]\\nrod_length = 0.001\\n'\n"
        "                  '[tolerances]\\nrod_length = {tolerance = 0.002}\\n[load]\\ntorque = 5.0\\n'))\n"
        "print([m for m in ('matplotlib', 'pyarrow', 'pandas', 'swingdrive.rig.io') if m in sys.modules])\n")
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "[]"


def test_result_objects_plot_and_give_plain_values():
    import json

    import swingdrive as sd

    d = sd.Design()
    te = sd.transmission_error(d, sd.paper_errors(d), step_deg=2.0)
    ax = te.plot()
    # the drawn curve is the result's TE in arcsec (gaps where invalid), against the ring angle in degrees
    x, y = ax.lines[0].get_data()
    assert np.allclose(x, np.degrees(te.ring_angle))
    assert np.allclose(y[te.valid], te.te[te.valid] * 180 / np.pi * 3600) and np.all(np.isnan(y[~te.valid]))
    mc = sd.monte_carlo(d, None, samples=512, seed=0, step_deg=6.0)
    fig = mc.plot()
    assert fig.axes  # histogram and CDF
    dd = mc.to_dict()
    json.dumps(dd, allow_nan=False)  # plain values only
    assert dd["samples"] == 512 and dd["summary"] == mc.summary()
    assert d.plot(20.0).axes


def test_loaded_drive_and_sweep_results_draw_themselves():
    """``.plot()`` of the datasheet, its torque-angle curve and a sweep draw the result's own numbers."""
    import matplotlib.pyplot as plt

    from swingdrive import ConfigError, Design
    from swingdrive.explore.sweep import SweepResult
    from swingdrive.load import LoadSpec, datasheet

    ds = datasheet(Design(), LoadSpec(), wg_angle=np.radians([0.0, 7.5, 15.0]), n_torque=5)
    ax = ds.plot()
    assert np.array_equal(ax.lines[0].get_ydata(), ds.curve.torque_Nm)
    ax = ds.plot("load_sharing")
    assert len(ax.lines) == Design().movable_teeth
    ax = ds.plot("pressure")
    assert ax.lines[-1].get_ydata()[0] == ds.allowable_pressure_MPa
    with pytest.raises(ConfigError, match=r"what='stress': choose one of torque_angle, load_sharing, pressure"):
        ds.plot("stress")
    ax = ds.curve.plot(rated_torque=ds.rated_torque_Nm)
    assert np.array_equal(ax.lines[0].get_xdata(), ds.curve.angle_arcmin)
    values = np.array([0.12, 0.15, 0.18])
    sw = SweepResult([("swing_coefficient", values)], {"outer_diameter": np.array([120.0, 125.0, 130.0])},
                     np.array([True, True, False]), [None, None, "undercut"], {"swing_coefficient": "-"})
    fig = sw.plot()
    line = fig.axes[0].lines[0]
    assert np.array_equal(line.get_xdata(), values)
    plt.close("all")


def test_the_paper_study_draws_its_figures(tmp_path):
    """``PaperStudy.plot`` writes the seven panels of Wei 2020, Fig. 6 and the overview."""
    import swingdrive as sd

    study = sd.paper_study(models=("linear",), step_deg=6.0, loaded_torque_Nm=None)
    files = study.plot(str(tmp_path) + "/")
    names = sorted(Path(f).name for f in files)
    assert len([n for n in names if n.startswith("fig6") and n != "fig6_overview.png"]) == 6 + 1
    assert "fig6_overview.png" in names and all(Path(f).stat().st_size > 1000 for f in files)
