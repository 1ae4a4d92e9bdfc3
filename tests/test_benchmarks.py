"""The benchmarks run in their quick mode and print their figures, so they do not rot (STYLE.md).

No timing is asserted here: speed is read off the benchmarks' output, never tested.
"""

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.mark.parametrize("script, figures", [
    ("te_bench.py", ["linear:", "exact:", "matmul"]),
    ("tolerance_bench.py", ["fraction_of_matmul_rate:"]),
    ("rig_bench.py", ["analyze", "peak RSS", "hysteresis"]),
    ("load_bench.py", ["datasheet", "matmul-times"]),
    ("explore_bench.py", ["evaluations_per_second:", "share_load:", "share_monte_carlo:"]),
    ("fuzz_edges.py", ["fuzz configs:", "fuzz web:", "fuzz rig:", "fuzz total crashes: 0"]),
])
def test_benchmark_quick_mode_prints_its_figures(script, figures):
    out = subprocess.run([sys.executable, str(BENCH / script), "--quick"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    for word in figures:
        assert word in out.stdout, (word, out.stdout[-2000:])
