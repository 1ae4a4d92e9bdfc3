"""Virtual test rig: simulate a recording of a drive with errors, analyse it, compare with the model.

Run: python examples/rig_round_trip.py  ->  writes rig_analysis.png and rig_comparison.png
(``--quick``: a 1 s recording instead of 2 s, for CI).
"""

import sys
import tempfile
from pathlib import Path

from swingdrive import PAPER_DESIGN
from swingdrive.rig.analysis import analyze_file
from swingdrive.rig.compare import compare_with_model
from swingdrive.rig.plot import plot_analysis, plot_comparison
from swingdrive.rig.synth import VirtualRig, write_recording
from swingdrive.rig.virtual import simulate_config
from swingdrive.te import paper_errors

QUICK = "--quick" in sys.argv
errors = paper_errors(PAPER_DESIGN)  # the paper's six errors, 0.006 mm each
# 1600 r/min, +-2" / +-10" encoders; 1 s still holds 4 whole output revolutions
table = simulate_config(PAPER_DESIGN, errors, VirtualRig(duration_s=1.0 if QUICK else 2.0))
path = Path(tempfile.mkdtemp()) / "run.parquet"
write_recording(path, table)
analysis = analyze_file(path, PAPER_DESIGN)
print(f"measured TE peak-to-peak {analysis.te_peak_to_peak_deg * 3600:.1f} arcsec")
plot_analysis(analysis, "rig_analysis.png")
comparison = compare_with_model(analysis, PAPER_DESIGN, errors)
print(f"model vs measurement: max difference {comparison.max_diff_deg * 3600:.1f} arcsec")
plot_comparison(comparison, "rig_comparison.png")
print("wrote rig_analysis.png, rig_comparison.png")
