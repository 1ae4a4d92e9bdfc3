"""Analyses built on the TE models: tolerance Monte Carlo, sensitivity, tolerance allocation.

- :mod:`~swingdrive.analysis.tolerance`: from tolerances (a :class:`ToleranceSpec`) to the distribution of TE
  over many built drives (fast matrix-product Monte Carlo, statistics, yield).
- :mod:`~swingdrive.analysis.sensitivity`: which error matters (the paper's one-at-a-time ranking,
  Sobol indices over the six error groups).
- :mod:`~swingdrive.analysis.allocation`: the cheapest tolerances that meet a TE budget at a yield.
- :mod:`~swingdrive.analysis.distributed`: the same studies on a dask.distributed cluster.
"""

import importlib

_LAZY = {  # public name -> submodule; loaded on first use so that importing a light submodule
    # (swingdrive.analysis.defaults, for the CLI) does not pull in SciPy
    name: "swingdrive.analysis.tolerance"
    for name in ("ToleranceResult", "ToleranceSpec", "default_tolerance_spec", "distribution_summary", "linear_te",
                 "monte_carlo", "quantile_ci", "yield_estimate")
}


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'swingdrive.analysis' has no attribute {name!r}")


__all__ = [
    "ToleranceResult", "ToleranceSpec", "default_tolerance_spec", "distribution_summary", "linear_te",
    "monte_carlo", "quantile_ci", "yield_estimate",
]
