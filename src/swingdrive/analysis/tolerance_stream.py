"""Bounded memory at any sample count: mergeable accumulators, a fine histogram, CSV rows chunk by chunk.

The fourth stage of :mod:`swingdrive.analysis.tolerance`. Up to ``store_limit`` assemblies
(default :func:`store_limit_default`: :data:`STORE_MIB` of per-assembly arrays) a run keeps every
assembly's metrics. Above it the run *streams*: each chunk's metrics are folded into exact,
mergeable accumulators (count, mean and variance, min, max, the yield and jam counts) and a histogram of
:data:`HIST_BINS` fine bins (:class:`StreamStats`), whose range is set by a pilot of
:data:`PILOT_SAMPLES` assemblies (:func:`stream_chunks`); percentiles are then known within one
bin width. Per-assembly rows can still be written as they arrive (:class:`CsvRows`).
"""

from __future__ import annotations

import math

import numpy as np

from swingdrive.analysis.tolerance_fast import METRICS
from swingdrive.analysis.tolerance_spec import BLOCK
from swingdrive.analysis.tolerance_stats import DEFAULT_CONFIDENCE, QUANTILES, bootstrap_ranks, check_confidence, mean_summary
from swingdrive.exceptions import ConfigError

STORE_MIB = 256  # [MiB] per-assembly arrays kept at most by default (~5e6 assemblies): above, the run streams
HIST_BINS = 2**16  # bins of a streamed metric's histogram: ~2e-5 of the range each, far below the
# sampling error of any percentile (p99 of 5e7 assemblies is known to ~1e-4 of its value)
HIST_PAD = 1.0  # the histogram spans the pilot's range widened by this many pilot spans on each side
PILOT_SAMPLES = 16 * BLOCK  # assemblies 0 .. 4095 set the histogram range (p99.98 of the pilot: its max)


def metric_table(part: dict) -> np.ndarray:
    """One chunk's metrics as columns ``(n, 4 + n_orders)``: METRICS, then the order amplitudes."""
    return np.column_stack([part[m] for m in METRICS] + [part["orders"]])


class StreamStats:
    """Mergeable accumulators of the per-assembly metrics (columns of :func:`metric_table`).

    Exact: count, mean and variance (each block of :data:`BLOCK` assemblies reduced on its own,
    blocks merged in order by Chan, Golub & LeVeque 1979, so the result does not depend on how
    blocks are grouped into chunks or on which worker computed them), min, max, the yield count
    for ``spec_rad`` and the jam count. Percentiles come from a histogram of :data:`HIST_BINS`
    fixed bins on ``[lo, lo + bins * width)`` plus an underflow and an overflow count: a
    percentile (and its bootstrap interval) is known within one bin width as long as its rank
    falls inside the bins (:meth:`unresolved`).
    """

    def __init__(self, lo, width, spec_rad=None, jam=False, bins=HIST_BINS):
        self.lo, self.width = np.asarray(lo, dtype=float), np.asarray(width, dtype=float)
        self.bins = int(bins)
        m = self.lo.size
        self.n = 0
        self.mean, self.m2 = np.zeros(m), np.zeros(m)
        self.min, self.max = np.full(m, np.inf), np.full(m, -np.inf)
        self.counts = np.zeros((m, self.bins + 2), dtype=np.int64)  # [underflow, bins..., overflow]
        self.spec_rad = spec_rad
        self.within = 0
        self.jam = 0 if jam else None
        self.next_start = 0

    @classmethod
    def from_pilot(cls, values, nonnegative, **kw) -> "StreamStats":
        """Histogram ranges from a pilot sample ``(n, m)``: its range widened by :data:`HIST_PAD` spans.

        A metric that cannot be negative starts at 0 at the lowest; a pilot with no spread gets a
        range of 1e-6 of its value (or 1e-15 rad) so that the bins have a positive width.
        """
        pmin, pmax = values.min(axis=0), values.max(axis=0)
        span = pmax - pmin
        pad = np.where(span > 0, HIST_PAD * span, np.maximum(np.abs(pmax) * 1e-6, 1e-15))
        lo = pmin - pad
        lo = np.where(nonnegative, np.maximum(lo, 0.0), lo)
        bins = kw.get("bins", HIST_BINS)
        return cls(lo, (pmax + pad - lo) / bins, **kw)

    @classmethod
    def from_range(cls, vmin, vmax, **kw) -> "StreamStats":
        """Bins spanning exactly ``[vmin, vmax]`` (the second pass, when the first one overflowed)."""
        bins = kw.get("bins", HIST_BINS)
        span = np.where(vmax > vmin, vmax - vmin, np.maximum(np.abs(vmax) * 1e-6, 1e-15))
        return cls(vmin, span * (1.0 + 1e-9) / bins, **kw)  # the 1e-9 keeps vmax in the last bin

    def add(self, start: int, part: dict) -> None:
        """Merge the metrics of assemblies ``start ..`` (whole blocks; chunks must come in order)."""
        if start != self.next_start:
            raise ValueError(f"start={start}: chunks must be merged in order (expected {self.next_start})")
        v = metric_table(part)
        n, m = v.shape
        self.next_start += n
        # histogram: one bincount over every column (integer counts: order does not matter)
        idx = np.floor((v - self.lo) / self.width)
        idx = np.clip(idx, -1, self.bins).astype(np.int64) + 1 + np.arange(m) * (self.bins + 2)
        self.counts += np.bincount(idx.ravel(), minlength=m * (self.bins + 2)).reshape(m, -1)
        np.minimum(self.min, v.min(axis=0), out=self.min)
        np.maximum(self.max, v.max(axis=0), out=self.max)
        if self.spec_rad is not None:
            self.within += int(np.count_nonzero(part["peak_to_peak"] <= self.spec_rad))
        if self.jam is not None:
            self.jam += int(np.count_nonzero(part["jam"]))
        # moments: each block alone, then merged block after block
        full = n // BLOCK
        groups = [v[: full * BLOCK].reshape(full, BLOCK, m)] if full else []
        if n > full * BLOCK:
            groups.append(v[full * BLOCK :][None])
        for g in groups:
            cnt = g.shape[1]
            mean_b = g.sum(axis=1) / cnt
            dev = g - mean_b[:, None, :]
            m2_b = np.einsum("bij,bij->bj", dev, dev)
            for mb, qb in zip(mean_b, m2_b):
                if self.n == 0:
                    self.mean, self.m2 = mb.copy(), qb.copy()
                else:
                    tot = self.n + cnt
                    delta = mb - self.mean
                    self.mean = self.mean + delta * (cnt / tot)
                    self.m2 = self.m2 + qb + delta * delta * (self.n * cnt / tot)
                self.n += cnt

    # --- reading the histogram ---------------------------------------------------------------
    def value_at_rank(self, j: int, rank: int) -> float | None:
        """The ``rank``-th smallest value (1-based) of column ``j``, to within one bin width.

        Interpolated in its bin as if the bin's values were evenly spread (midpoint rule); ``None``
        when the rank falls in the underflow or overflow count.
        """
        c = self.counts[j]
        if rank <= c[0] or rank > self.n - c[-1]:
            return None
        cum = np.cumsum(c[1:-1]) + c[0]
        b = int(np.searchsorted(cum, rank))  # first bin whose cumulative count reaches the rank
        before = cum[b] - c[1 + b]
        return float(self.lo[j] + (b + (rank - before - 0.5) / c[1 + b]) * self.width[j])

    def unresolved(self, confidence: float = DEFAULT_CONFIDENCE) -> list:
        """``(column, percentile name)`` whose rank or interval ranks fall outside the bins."""
        bad = []
        for j in range(self.lo.size):
            for q, name in QUANTILES:
                if any(self.value_at_rank(j, r) is None for r in bootstrap_ranks(self.n, q, confidence)):
                    bad.append((j, name))
        return bad

    def distribution_summary(self, j: int, confidence: float, scale: float = 1.0) -> dict:
        """The keys of :func:`distribution_summary` for column ``j`` (times ``scale``), and the resolution."""
        check_confidence(confidence)
        n = self.n
        std = math.sqrt(self.m2[j] / (n - 1)) if n > 1 else 0.0
        out = mean_summary(n, float(self.mean[j]) * scale, std * scale, confidence)
        out.update(min=float(self.min[j]) * scale, max=float(self.max[j]) * scale)
        for q, name in QUANTILES:
            k, lo, hi = bootstrap_ranks(n, q, confidence)
            vals = [self.value_at_rank(j, r) for r in (k, lo, hi)]
            if any(v is None for v in vals):
                raise ConfigError(f"confidence={confidence:g}: the {name} interval of this streamed run reaches "
                                  f"beyond its histogram range; use confidence=0.95 or store the values")
            out[name] = vals[0] * scale
            out[f"{name}_ci"] = [vals[1] * scale, vals[2] * scale]
        out["percentile_resolution"] = float(self.width[j]) * scale
        return out

    def coarse_histogram(self, j: int, bins: int) -> tuple[np.ndarray, np.ndarray]:
        """``(counts, edges)`` of column ``j`` over its occupied bins, merged into about ``bins`` bins."""
        inner = self.counts[j, 1:-1]
        used = np.flatnonzero(inner)
        a, b = (int(used[0]), int(used[-1]) + 1) if used.size else (0, 1)
        step = max(1, -(-(b - a) // bins))
        b = a + step * (-(-(b - a) // step))
        padded = np.zeros(b - a, dtype=np.int64)
        seg = inner[a : min(b, inner.size)]
        padded[: seg.size] = seg
        counts = padded.reshape(-1, step).sum(axis=1)
        edges = self.lo[j] + self.width[j] * np.arange(a, b + 1, step)
        return counts, edges


class CsvRows:
    """Per-assembly rows in arc-seconds, written chunk by chunk (``with CsvRows(path, orders, jam) as w``).

    Columns: ``assembly``, each metric, each order amplitude, and ``jam`` (rigid). Values carry 6
    significant digits (0.001" on a 60" peak-to-peak: finer than any TE rig resolves).
    """

    def __init__(self, path, orders, jam: bool):
        self.path, self.orders, self.jam = path, tuple(orders), bool(jam)
        self.fh = None

    def __enter__(self):
        self.fh = open(self.path, "w", newline="")
        head = ["assembly"] + [f"{m}_arcsec" for m in METRICS] + [f"order_{o}_arcsec" for o in self.orders]
        if self.jam:
            head.append("jam")
        self.fh.write(",".join(head) + "\r\n")  # the csv module's line ending (RFC 4180)
        return self

    def write(self, start: int, part: dict) -> None:
        """Rows of assemblies ``start .. start + n - 1`` from one chunk's metrics [rad]."""
        to_as = 180.0 / math.pi * 3600.0
        n = part["peak_to_peak"].shape[0]
        cols = [np.arange(start, start + n, dtype=float)] + [part[m] * to_as for m in METRICS]
        cols += [part["orders"][:, k] * to_as for k in range(len(self.orders))]
        fmt = ["%d"] + ["%.6g"] * (len(cols) - 1)
        if self.jam:
            cols.append(part["jam"].astype(float))
            fmt.append("%d")
        np.savetxt(self.fh, np.column_stack(cols), fmt=fmt, delimiter=",", newline="\r\n")

    def __exit__(self, *exc):
        self.fh.close()
        return False


class _NoRows:
    def __enter__(self):
        return self

    def write(self, start, part):
        pass

    def __exit__(self, *exc):
        return False


def csv_rows(path, orders, jam: bool):
    """A :class:`CsvRows` writer for ``path``, or one that writes nothing for ``path=None``."""
    return _NoRows() if path is None else CsvRows(path, orders, jam)


def store_limit_default(n_orders: int, rigid: bool) -> int:
    """Assemblies whose per-assembly arrays fit :data:`STORE_MIB` (8 bytes per metric and order, 1 for jam)."""
    per_assembly = 8 * (len(METRICS) + n_orders) + (1 if rigid else 0)
    return int(STORE_MIB * 2**20 // per_assembly)


def stream_chunks(run, samples, spec_rad, rigid, rows) -> StreamStats:
    """A streamed run: pilot, histogram ranges, the rest; a second pass if a percentile overflowed.

    ``run`` hands the chunks of an assembly range to a consumer in assembly order
    (``run.chunks(start, stop, consume)``, ``consume(a, b, part)``) and can start a second pass
    (``run.restart()``); ``rows`` receives every chunk of the first pass (:func:`csv_rows`).
    """
    kw = dict(spec_rad=spec_rad, jam=rigid)
    pilot_stop = min(samples, PILOT_SAMPLES)
    pilot = []
    run.chunks(0, pilot_stop, lambda a, b, part: (pilot.append((a, part)), rows.write(a, part)))
    values = np.concatenate([metric_table(p) for _, p in pilot])
    nonnegative = np.arange(values.shape[1]) != METRICS.index("mean")  # every metric but the mean is >= 0
    acc = StreamStats.from_pilot(values, nonnegative, **kw)
    for a, part in pilot:
        acc.add(a, part)
    pilot = values = None  # free the pilot rows before the main pass
    run.chunks(pilot_stop, samples, lambda a, b, part: (acc.add(a, part), rows.write(a, part)))
    if not acc.unresolved():
        return acc
    # a percentile or its interval lies beyond the pilot's range: bin the same assemblies again over
    # their exact [min, max] (deterministic: min and max do not depend on the chunking)
    again = StreamStats.from_range(acc.min, acc.max, **kw)
    run.restart()
    run.chunks(0, samples, lambda a, b, part: again.add(a, part))
    return again
