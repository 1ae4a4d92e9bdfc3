"""Names and values the whole package shares: angle units, the TE models and tooth combinations, WG steps.

One definition each, in a module that imports nothing but :mod:`math`, so that the CLI can build its
parser from it without loading NumPy (start-up stays ~0.2 s).

Angles. The library computes in radians; the CLI and the files speak degrees, and TE is quoted in
arc-seconds, the unit in which encoder accuracies and reducer TE specifications are rated. Each
factor below says which way it converts; there is no bare ``ARCSEC``, whose meaning (a factor? in
which unit?) a reader would have to guess.

WG steps. Each default step of the WG angle is named for its reason: the step sets how finely the TE
curve is sampled over one ring revolution, and so the sampling loss of its peak-to-peak (about
``1/n^2`` with ``n`` points per ring tooth space).
"""

import math

# --- angle units ------------------------------------------------------------------------------------
ARCSEC_PER_DEG = 3600.0  # arc-seconds in one degree
DEG_PER_ARCSEC = 1.0 / 3600.0  # degrees in one arc-second
ARCSEC_PER_RAD = 180.0 / math.pi * 3600.0  # arc-seconds in one radian (~206265)
RAD_PER_ARCSEC = math.pi / 180.0 / 3600.0  # radians in one arc-second (~4.85e-6)

# --- TE models and tooth combinations (MODEL.md sect. 6-7) -------------------------------------------
MODELS = ("paper", "linear", "exact")  # Wei 2020, eqs (1)-(27) as printed; signed first order; Newton solver
FIRST_ORDER_MODELS = ("paper", "linear")  # linear in the errors: an influence matrix, the fast Monte Carlo
COMBINES = ("single", "rigid", "loaded")  # one tooth followed; the unloaded drive (jam detection); load sharing
DRIVE_COMBINES = ("rigid", "loaded")  # the TE of the whole drive, all teeth engaged: what a built drive shows
LINEAR_COMBINES = ("single", "loaded")  # combines linear in the per-tooth TE (rigid takes a max over teeth)

# --- default WG steps [deg] ---------------------------------------------------------------------------
TE_STEP_DEG = 0.5  # a TE curve: 4320 points per ring revolution of the paper drive, ~360 per ring tooth peak
PAPER_STUDY_STEP_DEG = 0.25  # Wei 2020, Fig. 6 recomputed: twice as fine, the figures are compared by eye
MC_STEP_DEG = 1.0  # Monte Carlo, sensitivity, allocation, verify: 2160 points per ring revolution, ~180 per
# ring tooth space, enough for peak-to-peak within 0.1 % of the 0.5 deg grid (the ~1/n^2 sampling loss)
