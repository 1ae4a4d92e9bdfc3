"""Statistics of a tolerance Monte Carlo: percentiles with exact bootstrap intervals, the yield, the argument checks.

The third stage of :mod:`swingdrive.analysis.tolerance`, on plain arrays of per-assembly values:

- :func:`distribution_summary`: mean (normal interval), std, min, max and the 50/95/99 % points
  (:data:`QUANTILES`), each percentile with its bootstrap interval computed exactly
  (:func:`quantile_ci`, :func:`bootstrap_ranks`: no resampling noise, any sample size);
- :func:`yield_estimate`: the fraction of assemblies within a peak-to-peak budget, with the
  Wilson score interval (:func:`wilson_interval`).

The checks of the run's arguments (:func:`check_samples`, :func:`check_seed`,
:func:`check_confidence`, :func:`check_spec`) live here too: the allocation and the sensitivity
analyses take the same arguments and give the same messages.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from swingdrive.exceptions import ConfigError
from swingdrive.validation import is_integer, is_real, require_number

QUANTILES = ((0.50, "p50"), (0.95, "p95"), (0.99, "p99"))  # the percentiles every summary reports
DEFAULT_CONFIDENCE = 0.95
MAX_SAMPLES = 10**10  # assemblies: about a day at 1e5 per second on one machine; a larger count is a typo


def bootstrap_ranks(n: int, q: float, confidence: float) -> tuple[int, int, int]:
    """Ranks (1-based) of the ``q``-quantile and of its exact bootstrap interval in a sample of ``n``.

    In a bootstrap resample of size ``N`` the number of values at or below the ``j``-th order
    statistic ``x_(j)`` is Binomial(``N``, ``j/N``); the resample's ``q``-quantile (inverted-CDF
    definition, rank ``k = ceil(q N)``) is at or below ``x_(j)`` exactly when that count reaches
    ``k``. So the bootstrap distribution of the quantile is known in closed form and its
    ``alpha/2`` and ``1 - alpha/2`` points are order statistics.
    """
    alpha = 1.0 - confidence
    k = max(1, math.ceil(q * n - 1e-12))
    half = int(10 * math.sqrt(n * q * (1 - q)) + 10)
    j = np.arange(max(1, k - half), min(n, k + half) + 1)
    cdf = stats.binom.sf(k - 1, n, j / n)  # P(quantile* <= x_(j))
    lo = int(j[np.searchsorted(cdf, alpha / 2.0)]) if cdf[-1] >= alpha / 2 else n
    hi_pos = np.searchsorted(cdf, 1.0 - alpha / 2.0)
    hi = int(j[hi_pos]) if hi_pos < j.size else n
    return k, lo, hi


def quantile_ci(values, q: float, confidence: float = DEFAULT_CONFIDENCE) -> tuple[float, float]:
    """Bootstrap percentile interval of the ``q``-quantile, computed exactly (infinitely many resamples).

    The interval's ends are order statistics (:func:`bootstrap_ranks`): the same interval as the
    resampling percentile bootstrap, without its resampling noise and in ``O(N log N)`` for any ``N``.
    """
    x = np.sort(np.asarray(values, dtype=float))
    if x.size == 0:
        return (float("nan"), float("nan"))
    _, lo, hi = bootstrap_ranks(x.size, q, confidence)
    return float(x[lo - 1]), float(x[hi - 1])


def distribution_summary(values, confidence: float = DEFAULT_CONFIDENCE) -> dict:
    """Mean, std, min, max and the 50/95/99 % points of a sample, with confidence intervals.

    The mean's interval is the normal one (``z sigma / sqrt N``); the percentiles' intervals are
    the exact bootstrap intervals of :func:`quantile_ci`.
    """
    check_confidence(confidence)
    v = np.asarray(values, dtype=float)
    n = v.size
    mean = float(v.mean())
    std = float(v.std(ddof=1)) if n > 1 else 0.0
    out = mean_summary(n, mean, std, confidence)
    out.update(min=float(v.min()), max=float(v.max()))
    for q, name in QUANTILES:
        out[name] = float(np.quantile(v, q))
        out[f"{name}_ci"] = list(quantile_ci(v, q, confidence))
    return out


def mean_summary(n, mean, std, confidence):
    """``{"mean", "std", "mean_ci"}``: the mean of ``n`` values with its normal interval ``z std / sqrt(n)``."""
    z = stats.norm.ppf(0.5 + confidence / 2.0)
    half = z * std / math.sqrt(n)
    return {"mean": mean, "std": std, "mean_ci": [mean - half, mean + half]}


def yield_estimate(peak_to_peak, spec_rad: float, confidence: float = DEFAULT_CONFIDENCE) -> dict:
    """Fraction of assemblies with peak-to-peak TE <= ``spec_rad`` [rad], with a Wilson score interval."""
    spec_rad = check_spec(spec_rad)
    check_confidence(confidence)
    v = np.asarray(peak_to_peak)
    return wilson_interval(int(np.count_nonzero(v <= spec_rad)), v.size, confidence)


def wilson_interval(count: int, n: int, confidence: float) -> dict:
    """Yield ``count / n`` with its Wilson score interval (Wilson 1927)."""
    p = count / n
    z = stats.norm.ppf(0.5 + confidence / 2.0)
    den = 1.0 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return {"yield": p, "ci": [max(0.0, mid - half), min(1.0, mid + half)], "samples": n}


def check_spec(spec_rad):
    """The peak-to-peak budget ``spec_rad`` [rad] as a float; a positive number, else :class:`ConfigError`."""
    spec_rad = require_number(spec_rad, "spec", unit="rad", allow_negative=False)
    if spec_rad <= 0:
        raise ConfigError(f"spec={spec_rad:g}: the peak-to-peak TE budget must be positive")
    return spec_rad


def check_confidence(confidence):
    """A confidence level strictly between 0 and 1, else :class:`ConfigError`."""
    if not is_real(confidence) or not 0.0 < confidence < 1.0:
        raise ConfigError(f"confidence={confidence!r}: must lie strictly between 0 and 1")


def check_samples(samples, name="samples"):
    """An assembly count as an int in ``[1, MAX_SAMPLES]``; ``name`` is the argument the message names."""
    if not is_integer(samples) or samples < 1:
        raise ConfigError(f"{name}={samples!r}: must be an integer >= 1")
    if samples > MAX_SAMPLES:
        raise ConfigError(f"{name}={samples:.3g}: must be at most {MAX_SAMPLES:.0e} assemblies (split the run)")
    return int(samples)


def check_seed(seed):
    """A seed of the random streams as an int >= 0, else :class:`ConfigError`."""
    if not is_integer(seed) or seed < 0:
        raise ConfigError(f"seed={seed!r}: must be an integer >= 0")
    return int(seed)
