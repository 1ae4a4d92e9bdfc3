"""Analyses built on the TE models: tolerance Monte Carlo, sensitivity, tolerance allocation.

- :mod:`~swingdrive.analysis.tolerance`: from a ``[tolerances]`` table to the distribution of TE
  over many built drives (fast matrix-product Monte Carlo, statistics, yield).
- :mod:`~swingdrive.analysis.sensitivity`: which error matters (the paper's one-at-a-time ranking,
  Sobol indices over the six error groups).
- :mod:`~swingdrive.analysis.allocation`: the cheapest tolerances that meet a TE budget at a yield.
- :mod:`~swingdrive.analysis.distributed`: the same studies on a dask.distributed cluster.
"""

from swingdrive.analysis.tolerance import (
    ToleranceResult,
    ToleranceSpec,
    default_tolerance_table,
    distribution_summary,
    linear_te,
    monte_carlo,
    quantile_ci,
    tolerances_from_table,
    yield_estimate,
)

__all__ = [
    "ToleranceResult", "ToleranceSpec", "default_tolerance_table", "distribution_summary", "linear_te",
    "monte_carlo", "quantile_ci", "tolerances_from_table", "yield_estimate",
]
