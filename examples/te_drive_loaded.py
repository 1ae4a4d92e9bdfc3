"""TE of the whole drive under load: how ten teeth average one tooth's error.

Run: python examples/te_drive_loaded.py  ->  writes te_drive_loaded.png (``--quick``: 2 deg steps, for CI)
"""

import sys

import matplotlib.pyplot as plt

from swingdrive import PAPER_DESIGN
from swingdrive.plot.te_plots import plot_te
from swingdrive.te import paper_errors, transmission_error

STEP_DEG = 2.0 if "--quick" in sys.argv else 0.5  # WG step [deg]
errors = paper_errors(PAPER_DESIGN)  # all six errors of the paper's study together
fig, ax = plt.subplots(figsize=(10, 4))
for combine in ("single", "loaded"):
    res = transmission_error(PAPER_DESIGN, errors, model="exact", combine=combine, step_deg=STEP_DEG)
    plot_te(res, ax, label=f"{combine}: peak-to-peak {res.peak_to_peak() * 206264.8:.1f} arcsec", unit="arcsec")
ax.set_title("paper's drive, all six errors at 0.006 mm: one tooth vs the loaded drive (exact model)")
ax.legend()
fig.tight_layout()
fig.savefig("te_drive_loaded.png", dpi=110)
print("wrote te_drive_loaded.png")
