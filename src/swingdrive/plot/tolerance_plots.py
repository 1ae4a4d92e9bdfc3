"""Figures of the tolerance analyses: TE distribution (histogram and CDF), Sobol and OAT bar charts.

Each function draws a result object computed elsewhere (:mod:`swingdrive.analysis`) and returns
the matplotlib Figure; nothing is computed here but unit conversions.
"""

from __future__ import annotations

import math

import numpy as np

from swingdrive.constants import ARCSEC_PER_RAD


def plot_tolerance_distribution(result, spec_rad: float | None = None, fig=None):
    """Histogram and empirical CDF of the peak-to-peak TE [arcsec] over the simulated assemblies.

    A streamed result (no per-assembly values) is drawn from its histogram and its summary's
    percentiles and yield.

    Parameters
    ----------
    result : ToleranceResult
    spec_rad : float, optional
        Peak-to-peak budget [rad]: drawn as a line, with the yield in the legend (a streamed result
        knows the yield for the budget it was run with only).
    """
    import matplotlib.pyplot as plt

    fig = fig or plt.figure(figsize=(9, 3.8))
    ax1, ax2 = fig.subplots(1, 2)
    if result.streamed:
        counts, edges = result.histogram("peak_to_peak", bins=100)
        edges = edges * ARCSEC_PER_RAD
        ax1.stairs(counts, edges, fill=True, color="tab:blue", alpha=0.8)
        ax2.plot(edges, np.concatenate([[0.0], np.cumsum(counts)]) / result.samples, color="tab:blue", lw=1.5)
        summ = result.summary(spec_rad)["peak_to_peak_deg"]
        quantiles = {q: summ[f"p{int(q * 100)}"] * 3600.0 for q in (0.95, 0.99)}
        yield_at = (lambda s: result.yield_at(spec_rad)["yield"]) if spec_rad is not None else None
    else:
        p2p = np.asarray(result.peak_to_peak) * ARCSEC_PER_RAD
        ax1.hist(p2p, bins=min(100, max(10, int(math.sqrt(p2p.size)))), color="tab:blue", alpha=0.8)
        xs = np.sort(p2p)
        ax2.plot(xs, np.arange(1, xs.size + 1) / xs.size, color="tab:blue", lw=1.5)
        quantiles = {q: float(np.quantile(p2p, q)) for q in (0.95, 0.99)}
        yield_at = lambda s: float(np.mean(p2p <= s))  # noqa: E731
    ax1.set_xlabel("TE peak-to-peak over one ring revolution [arcsec]")
    ax1.set_ylabel("assemblies")
    ax2.set_xlabel("TE peak-to-peak [arcsec]")
    ax2.set_ylabel("cumulative fraction")
    ax2.set_ylim(0, 1.02)
    for q, ls in ((0.95, "--"), (0.99, ":")):
        v = quantiles[q]
        ax2.axvline(v, color="gray", ls=ls, lw=1, label=f"p{int(q * 100)} = {v:.2f}\"")
    if spec_rad is not None:
        s = spec_rad * ARCSEC_PER_RAD
        y = yield_at(s)
        for ax in (ax1, ax2):
            ax.axvline(s, color="tab:red", lw=1.5, label=f"spec {s:.1f}\": yield {100 * y:.2f} %")
        ax1.legend(fontsize=8)
    ax2.legend(fontsize=8, loc="lower right")
    ax2.grid(alpha=0.3)
    fig.suptitle(f"{result.samples} assemblies, model {result.model}, combine {result.combine}, seed {result.seed}",
                 fontsize=10)
    fig.tight_layout()
    return fig


def plot_sobol(result, fig=None):
    """Bar chart of first- and total-order Sobol indices per error group, with confidence intervals."""
    import matplotlib.pyplot as plt

    fig = fig or plt.figure(figsize=(8, 3.8))
    ax = fig.subplots()
    x = np.arange(len(result.groups))
    w = 0.38
    ax.bar(x - w / 2, result.S1, w, yerr=result.S1_conf, capsize=3, label="first order S1", color="tab:blue")
    ax.bar(x + w / 2, result.ST, w, yerr=result.ST_conf, capsize=3, label="total order ST", color="tab:orange")
    ax.set_xticks(x, [g.replace("_", "\n") for g in result.groups], fontsize=8)
    ax.set_ylabel(f"Sobol index of TE {result.metric.replace('_', '-')}")
    ax.axhline(0, color="k", lw=0.6)
    ax.set_ylim(min(-0.05, float(np.min(result.S1 - result.S1_conf)) - 0.02), 1.05)
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    ax.set_title(f"Sobol indices ({int(result.confidence * 100)} % intervals), N = {result.samples}, "
                 f"model {result.model}, combine {result.combine}", fontsize=10)
    fig.tight_layout()
    return fig


def plot_oat(result, fig=None):
    """Bar chart of the one-at-a-time max |TE| [deg] of each error group (the paper's ranking)."""
    import matplotlib.pyplot as plt

    fig = fig or plt.figure(figsize=(8, 3.8))
    ax = fig.subplots()
    x = np.arange(len(result.groups))
    ax.bar(x, np.degrees(result.max_abs), color="tab:blue")
    ax.set_xticks(x, [g.replace("_", "\n") for g in result.groups], fontsize=8)
    ax.set_ylabel("max |TE| [deg]")
    ax.grid(axis="y", alpha=0.3)
    ax.set_title(f"One error type at a time, model {result.model}, combine {result.combine}", fontsize=10)
    fig.tight_layout()
    return fig
