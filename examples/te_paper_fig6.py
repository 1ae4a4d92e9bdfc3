"""Wei 2020, Fig. 6 recomputed: TE of one tooth under each of the six component errors.

Run: python examples/te_paper_fig6.py  ->  writes te_paper_fig6.png (``--quick``: 2 deg steps, for CI)
"""

import sys

import matplotlib.pyplot as plt

from swingdrive.plot.te_plots import plot_te
from swingdrive.te.study import GROUP_LABELS, paper_study

study = paper_study(models=("paper", "exact"), step_deg=2.0 if "--quick" in sys.argv else 0.5)
fig, axes = plt.subplots(4, 2, figsize=(12, 10), sharex=True)
for ax, group in zip(axes.ravel(), GROUP_LABELS):
    for model in study.models:
        plot_te(study.curves[(group, model)], ax, label=model)
    ax.set_title(GROUP_LABELS[group], fontsize=9)
axes[0, 0].legend(fontsize=8)
axes.ravel()[-1].axis("off")
fig.suptitle("Printed model (Wei 2020, eqs (1)-(27)) vs exact contact solution, errors 0.006 mm")
fig.tight_layout()
fig.savefig("te_paper_fig6.png", dpi=110)
print("wrote te_paper_fig6.png")
