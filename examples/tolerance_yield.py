"""How many drives built to the paper's tolerances meet a 60 arcsec TE budget? (Monte Carlo)

Run: python examples/tolerance_yield.py  ->  writes tolerance_yield.png (``--quick``: 2000 assemblies, for CI)
"""

import math
import sys

from swingdrive import PAPER_DESIGN
from swingdrive.analysis.tolerance import monte_carlo
from swingdrive.plot.tolerance_plots import plot_tolerance_distribution

SPEC = math.radians(60.0 / 3600.0)  # 60 arcsec peak-to-peak budget [rad]
SAMPLES = 2_000 if "--quick" in sys.argv else 20_000
result = monte_carlo(PAPER_DESIGN, None, samples=SAMPLES, seed=1, model="linear", combine="loaded", spec_rad=SPEC)
y = result.yield_at(SPEC)
print(f"yield at 60 arcsec: {y['yield']:.1%} (95 % CI {y['ci'][0]:.1%} .. {y['ci'][1]:.1%}, {y['samples']} assemblies)")
fig = plot_tolerance_distribution(result, spec_rad=SPEC)
fig.savefig("tolerance_yield.png", dpi=110)
print("wrote tolerance_yield.png")
