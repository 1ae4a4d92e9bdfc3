"""Gallery: the paper's drive at four WG angles, and its profiles.

Run ``python examples/plot_drive.py``; it writes ``plot_drive.png`` and ``plot_profiles.png`` in
the current directory (``--quick`` is accepted and changes nothing: it is quick already). The
drive is Wei 2020's example (Zk = 12, Zh = 2, Zb = 10, A = 0.18 rad);
over a quarter WG turn every tooth passes half a cycle, so the four pictures show the rollers
being pushed out by the WG lobes (lift, orange) and retreating (return, green).
"""

import math

import matplotlib.pyplot as plt

from swingdrive import Design
from swingdrive.plot import plot_drive, plot_profiles, save_figure


def main():
    design = Design()
    fig, axes = plt.subplots(2, 2, figsize=(16, 14))
    for ax, deg in zip(axes.ravel(), (0, 30, 60, 90)):
        plot_drive(design, math.radians(deg), ax=ax)
        if deg:
            ax.get_legend().remove()
    fig.tight_layout()
    save_figure(fig, "plot_drive.png", dpi=110)
    save_figure(plot_profiles(design), "plot_profiles.png")
    print("wrote plot_drive.png, plot_profiles.png")


if __name__ == "__main__":
    main()
