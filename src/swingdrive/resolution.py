"""The resolution of the model's numbers: below it a value is round-off, shown as 0.

Two results are exactly zero in theory but come out as round-off: transmission errors that cancel
(the eccentricities of the loaded drive, a pitch error that is the same on every tooth) print as
1.6e-13 arcsec, and a Sobol index of an input with no effect as -1.8e-17. Showing them as data
makes them look like a solver instability. Every table of the CLI, the web app and the report
therefore shows a value below the resolution as 0 and states the resolution once.

- TE: :data:`TE_RESOLUTION_ARCSEC` = 1e-6 arcsec. The exact model converges each ring angle to
  ``TOL_Q = 1e-13 rad`` (2e-8 arcsec, :mod:`swingdrive.te.exact`); the first-order models cancel
  to about 1e-13 arcsec. A micro-arcsecond sits 50 times above the first and is still 6 orders of
  magnitude below the finest encoder of a test rig (the paper's input encoder: +-2 arcsec). It is
  also the web app's display floor.
- Variance-based indices (Sobol S1, ST): :data:`INDEX_RESOLUTION` = 1e-6. An index is a ratio of
  variance estimates; a first-order index of an input with no effect is the difference of two
  equal sums, whose round-off is ~1e-16 of the output variance. The statistical uncertainty of the
  estimate (its confidence interval, reported alongside) is far larger and is not hidden.
"""

from __future__ import annotations

import numpy as np

TE_RESOLUTION_ARCSEC = 1e-6  # [arcsec]
TE_RESOLUTION_DEG = TE_RESOLUTION_ARCSEC / 3600.0  # [deg]
TE_RESOLUTION_RAD = float(np.radians(TE_RESOLUTION_DEG))  # [rad]
INDEX_RESOLUTION = 1e-6  # [-]


def floor(values, resolution: float):
    """``values`` with every entry of magnitude below ``resolution`` set to 0 (NaN and None kept).

    Accepts a number, ``None`` or an array-like; returns the same kind (a float for a number, an
    ndarray for an array).
    """
    if values is None:
        return None
    if np.isscalar(values):
        v = float(values)
        return 0.0 if abs(v) < resolution else v
    arr = np.asarray(values, dtype=float)
    return np.where(np.abs(arr) < resolution, 0.0, arr)


def te_arcsec(value):
    """A TE [arcsec] (number or array) with round-off below :data:`TE_RESOLUTION_ARCSEC` shown as 0."""
    return floor(value, TE_RESOLUTION_ARCSEC)


def index(value):
    """A variance-based index with round-off below :data:`INDEX_RESOLUTION` shown as 0."""
    return floor(value, INDEX_RESOLUTION)


def te_note() -> str:
    """The one line that states the TE resolution under a table."""
    return f"TE below {TE_RESOLUTION_ARCSEC:g} arcsec (the model's resolution, round-off) is shown as 0."


def index_note() -> str:
    """The one line that states the resolution of variance-based indices under a table."""
    return f"indices below {INDEX_RESOLUTION:g} in magnitude (round-off) are shown as 0."
