"""The result of a tolerance Monte Carlo: per-assembly metrics (or their streamed accumulators) and their summary.

:class:`ToleranceResult` is what :func:`swingdrive.analysis.tolerance.monte_carlo` returns: the
metrics of every assembly [rad] when they were kept, or the mergeable accumulators of a streamed
run (:class:`~swingdrive.analysis.tolerance_stream.StreamStats`), with the statistics
(:mod:`swingdrive.analysis.tolerance_stats`), the yield, a plot and the CSV rows built on them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from swingdrive.analysis.tolerance_fast import METRICS
from swingdrive.analysis.tolerance_spec import ToleranceSpec
from swingdrive.analysis.tolerance_stats import (
    DEFAULT_CONFIDENCE,
    check_confidence,
    check_spec,
    distribution_summary,
    wilson_interval,
    yield_estimate,
)
from swingdrive.analysis.tolerance_stream import CsvRows, StreamStats
from swingdrive.exceptions import ConfigError
from swingdrive.validation import check_choice as _choice


@dataclass
class ToleranceResult:
    """Metrics of the simulated assemblies [rad] and the settings that produced them.

    Attributes
    ----------
    peak_to_peak, max_abs, rms, mean : ndarray (samples,) [rad], or None when streamed
    orders : tuple of int; order_amplitude : ndarray (samples, n_orders) [rad], or None when streamed
    jam : ndarray of bool (samples,) or None: ``rigid`` only, an assembly jams at some angle.
    stats : StreamStats or None: the mergeable accumulators of a streamed run (``samples`` above
        ``store_limit``), which then replace the per-assembly arrays.
    """

    model: str
    combine: str
    samples: int
    seed: int
    orders: tuple
    peak_to_peak: np.ndarray | None
    max_abs: np.ndarray | None
    rms: np.ndarray | None
    mean: np.ndarray | None
    order_amplitude: np.ndarray | None
    jam: np.ndarray | None
    spec: ToleranceSpec
    info: dict = field(default_factory=dict)
    stats: StreamStats | None = None

    @property
    def streamed(self) -> bool:
        """True when only the accumulators were kept (no per-assembly arrays)."""
        return self.stats is not None

    def _not_stored(self, what):
        return ConfigError(f"{what}: the per-assembly values of this run were not kept (samples={self.samples} > "
                           f"store_limit={self.info.get('store_limit')}); pass csv= to monte_carlo to keep every row, "
                           f"or a larger store_limit")

    def metric(self, name: str) -> np.ndarray:
        """The per-assembly values of one metric [rad].

        Parameters
        ----------
        name : str
            One of :data:`~swingdrive.analysis.tolerance_fast.METRICS`: ``"peak_to_peak"``,
            ``"max_abs"``, ``"rms"``, ``"mean"``.

        Returns
        -------
        ndarray (samples,)
            The metric of each assembly [rad].

        Raises
        ------
        ConfigError
            ``name`` is not a metric, or the run was streamed and kept no per-assembly values.
        """
        _choice("metric", name, METRICS)
        if self.streamed:
            raise self._not_stored(f"metric={name!r}")
        return getattr(self, name)

    def yield_at(self, spec_rad: float, confidence: float = DEFAULT_CONFIDENCE) -> dict:
        """``P(peak_to_peak <= spec)`` with a Wilson interval; see :func:`yield_estimate`.

        A streamed run counted the yield for the ``spec_rad`` given to :func:`monte_carlo` only.
        """
        if not self.streamed:
            return yield_estimate(self.peak_to_peak, spec_rad, confidence)
        spec_rad = check_spec(spec_rad)
        check_confidence(confidence)
        counted = self.stats.spec_rad
        if counted is None or not math.isclose(spec_rad, counted, rel_tol=1e-12, abs_tol=0.0):
            have = "no spec" if counted is None else f"spec={counted:g} rad only"
            raise ConfigError(f"spec={spec_rad:g} rad: this streamed run counted its yield for {have}; "
                              f"pass spec_rad={spec_rad:g} to monte_carlo")
        return wilson_interval(self.stats.within, self.stats.n, confidence)

    def plot(self, spec_rad: float | None = None, fig=None):
        """Histogram and CDF of the peak-to-peak TE [arcsec], with the budget ``spec_rad`` [rad] if given.

        Returns the matplotlib Figure (:func:`swingdrive.plot.tolerance_plots.plot_tolerance_distribution`).
        """
        from swingdrive.plot.tolerance_plots import plot_tolerance_distribution

        return plot_tolerance_distribution(self, spec_rad=spec_rad, fig=fig)

    def to_dict(self, spec_rad: float | None = None) -> dict:
        """The settings of the run and its :meth:`summary` (statistics in degrees), as plain values."""
        return {"model": self.model, "combine": self.combine, "samples": self.samples, "seed": self.seed,
                "orders": list(self.orders), "streamed": self.streamed, "summary": self.summary(spec_rad)}

    def summary(self, spec_rad: float | None = None, confidence: float = DEFAULT_CONFIDENCE) -> dict:
        """Statistics in degrees: ``{"samples", "peak_to_peak_deg": {...}, "max_abs_deg": {...}, ...}``.

        ``spec_rad`` defaults to the budget given to :func:`monte_carlo` (if any). A streamed run
        adds ``"streamed": True`` and, per metric, ``"percentile_resolution"``: the histogram bin
        width [deg] within which its percentiles and their intervals are known.
        """
        if spec_rad is None:
            spec_rad = self.info.get("spec_rad")
        out = {"samples": self.samples, "seed": self.seed, "model": self.model, "combine": self.combine}
        if self.streamed:
            out["streamed"] = True
            to_deg = 180.0 / math.pi
            for j, name in enumerate(METRICS):
                out[f"{name}_deg"] = self.stats.distribution_summary(j, confidence, to_deg)
            out["orders_deg"] = {str(o): self.stats.distribution_summary(len(METRICS) + k, confidence, to_deg)
                                 for k, o in enumerate(self.orders)}
            if self.stats.jam is not None:
                out["jam_fraction"] = self.stats.jam / self.stats.n
        else:
            for name in METRICS:
                out[f"{name}_deg"] = distribution_summary(np.degrees(self.metric(name)), confidence)
            out["orders_deg"] = {str(o): distribution_summary(np.degrees(self.order_amplitude[:, k]), confidence)
                                 for k, o in enumerate(self.orders)}
            if self.jam is not None:
                out["jam_fraction"] = float(self.jam.mean())
        if spec_rad is not None:
            y = self.yield_at(spec_rad, confidence)
            out["spec_arcsec"] = math.degrees(spec_rad) * 3600.0
            out["yield"] = y["yield"]
            out["yield_ci"] = y["ci"]
        out.update({k: v for k, v in self.info.items() if k in ("exact_check",)})
        return out

    def histogram(self, name: str = "peak_to_peak", bins: int = 100) -> tuple[np.ndarray, np.ndarray]:
        """``(counts, edges [rad])`` of a metric's distribution (for plots).

        Stored runs bin the values; streamed runs merge the fine histogram's bins into about
        ``bins`` (the under/overflow counts of a streamed run, if any, are left out).
        """
        if not self.streamed:
            v = self.metric(name)
            return np.histogram(v, bins=bins)
        return self.stats.coarse_histogram(METRICS.index(name), bins)

    def write_csv(self, path) -> None:
        """One row per assembly: index and every metric in arc-seconds."""
        if self.streamed:
            raise self._not_stored("write_csv")
        part = {k: getattr(self, k) for k in METRICS}
        part.update(orders=self.order_amplitude, jam=self.jam)
        with CsvRows(path, self.orders, self.jam is not None) as out:
            out.write(0, part)
