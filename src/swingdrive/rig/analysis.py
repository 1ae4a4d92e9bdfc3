"""Transmission error measured on the rig: from two encoder angles to a synchronous average and orders.

The rig of Wei 2020, sect. 6 reads the input (wave generator) angle ``phi`` and the output (ring)
angle ``eta`` with two encoders. The transmission error is (MODEL.md sect. 2)

    TE = d * s * (eta - phi / (s i)),

``s i`` being the signed ratio (``Design.signed_ratio``; ``s = -1`` when the ring turns against
the wave generator) and ``d`` the sense in which the input turned. The factors ``d s`` keep the
contract's sign for any sense of rotation: positive TE means the output is ahead in its direction
of rotation. For the default drive turning forwards (``d = s = 1``) this is ``eta - phi / i``.

Why each step:

* **Unwrap** (done by :mod:`swingdrive.rig.cleaning`): encoders report angles modulo 360 deg.
* **Zero offset**: the two encoders' zeros are unknown, so a constant TE carries no information;
  the mean of the synchronous average is removed and reported as ``offset_deg``.
* **Linear drift** (on request): slow thermal growth or a slipping coupling adds a ramp. It is
  estimated from the means of whole revolutions, which a periodic TE cannot bias, and removed from
  every sample (so the average does not get a saw-tooth).
* **Uniform input angle**: samples are uniform in time, the speed ripples; resampling the TE by
  linear interpolation at equal steps of input angle makes the data periodic in angle, which is
  what the drive's errors are. The bins are at the nominal ring angle ``theta = phi / (s i)`` read
  from the input encoder (the WG frame of the model), the WG turn being resolved by the output
  encoder; order phases are in that frame.
* **Synchronous average** over whole output revolutions (over whole *hunting periods* when the
  ratio is not an integer: ``Zh / gcd(Zk, Zh)`` output revolutions bring every member back to the
  same place): it keeps what repeats with the drive and divides what does not (noise, speed
  ripple at other frequencies) by about ``sqrt(revolutions)``.
* **Order spectrum** of the average, orders per output revolution. An amplitude is that of the
  sinusoid of that order, ``TE(theta) = sum A_k cos(k theta + phase_k)``. The linear resampling of
  samples smooths the TE: with weights ``w`` between samples ``delta`` apart, a gain
  ``1 - (delta^2 / 2) E[w (1 - w)] k^2`` at order ``k`` (measured from the weights used). The
  amplitudes are corrected for it where it is at least 0.9; higher orders count as not resolved. The average itself is left as measured, and
  :meth:`RigAnalysis.resampling_response` lets a model be filtered alike.

What the average cannot remove: encoder errors are periodic in their own shaft angle, so they are
synchronous too. The output encoder's error (+-10" on the paper's rig) lands on orders 1, 2, 3 ...
unattenuated; the input encoder's (+-2") on orders ``i, 2i, ...`` divided by ``i``. These set the
floor of what the rig can claim about those orders.

Gaps: resampled points that fall in a gap of the recording are excluded (NaN) from every average;
each bin must still see at least one revolution.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from swingdrive.constants import ARCSEC_PER_DEG
from swingdrive.design import PAPER_DESIGN, Design
from swingdrive.exceptions import ConfigError, DataError
from swingdrive.rig.averaging import coefficient_sigma, order_spectrum, raw_statistics, remove_linear_drift
from swingdrive.rig.cleaning import Recording, RepairReport
from swingdrive.rig.io import open_recording
from swingdrive.rig.sources import ReadOptions
from swingdrive.validation import is_real

RATIO_TOLERANCE = 0.02  # the measured input/output ratio must match the design's within 2 %: the
# largest TE of the paper's drive (~0.05 deg) moves it by far less over one output revolution
# (0.05/360 ~ 1e-4), whereas a wrong config, swapped columns or wrong encoder lines are off by far more.
MAX_BINS_PER_REV = 1 << 16  # resampling finer than 65536 points per output revolution adds nothing
MIN_BINS_PER_REV = 64
TRACE_SECONDS = 1.0  # the raw TE kept for the time plot (Wei 2020, Fig. 10 shows one second)
TRACE_REVOLUTIONS = 12  # revolutions kept for the overlay plot
DEFAULT_TOP_ORDERS = 8  # strongest orders listed beside the expected ones


def te_from_angles(input_deg, output_deg, signed_ratio: float, input_direction: float = 1.0):
    """Transmission error from unwrapped encoder angles (MODEL.md sect. 2).

    Parameters
    ----------
    input_deg : array_like
        Cumulative wave generator (input) angle ``phi`` [deg].
    output_deg : array_like
        Cumulative ring (output) angle ``eta`` [deg].
    signed_ratio : float
        ``s i``: input turns per output turn, negative when the ring turns against the input [-].
    input_direction : float
        ``d = +1`` if the input turned counter-clockwise (positive), ``-1`` otherwise.

    Returns
    -------
    ndarray
        ``TE = d s (eta - phi / (s i))`` [deg]; positive = output ahead in its direction of rotation.
    """
    s = 1.0 if signed_ratio > 0 else -1.0
    return input_direction * s * (np.asarray(output_deg, float) - np.asarray(input_deg, float) / signed_ratio)


def hunting_revolutions(design: Design) -> int:
    """Output revolutions after which wave generator and ring are both back where they started [-].

    The ring turns ``Zh / gcd(Zk, Zh)`` times while the WG turns ``Zk / gcd(Zk, Zh)`` times; for the
    paper's drive (``Zk = 12``, ``Zh = 2``) that is 1.
    """
    return design.waves // math.gcd(design.ring_teeth, design.waves)


@dataclass(frozen=True)
class ExpectedOrder:
    """An order [per output revolution] at which a component error is expected to show."""

    order: float
    label: str


def expected_orders(design: Design) -> list[ExpectedOrder]:
    """The orders (per output revolution) at which the drive's errors appear, with their causes.

    * 1: the ring turns once (ring eccentricity, output encoder error);
    * ``i``: the WG turns once (WG eccentricity; input encoder error / i);
    * ``Zb``: a given ring tooth space passes the ``Zb`` rods (an error of one tooth space);
    * ``Zk = Zh i``: a WG lobe passes a given rod (an error of one rod); also the number of ring
      teeth, the "12 peaks per ring revolution" of Wei 2020, sect. 6;
    * ``lcm(Zh, Zb) i``: the WG has advanced to the next equivalent set of tooth phases
      (errors common to all teeth, e.g. a ring form error, a constant WG profile error);
    * ``lcm(2 Zh, Zb) i``: tooth handovers, a tooth starting or ending its lift
      (``u_j = Zh (phi - 2 pi j / Zb)`` crosses a multiple of pi; for the paper's drive
      ``lcm(4, 10) = 20`` per WG revolution, i.e. ``movable_teeth x waves``, = 120 per ring turn).

    Coinciding orders are merged with both labels.
    """
    zk, zh, zb = design.ring_teeth, design.waves, design.movable_teeth
    i = Fraction(zk, zh)
    lcm = lambda a, b: a * b // math.gcd(a, b)  # noqa: E731
    items = [
        (Fraction(1), "ring revolution"),
        (i, "WG revolution"),
        (Fraction(zb), f"a ring tooth space passes the {zb} rods"),
        (Fraction(zk), f"ring teeth (Zk = {zk}): a WG lobe passes a rod"),
        (lcm(zh, zb) * i, "next equivalent tooth set (errors common to all teeth)"),
        (lcm(2 * zh, zb) * i, f"tooth handovers ({lcm(2 * zh, zb)} per WG revolution)"),
    ]
    merged: dict[Fraction, list[str]] = {}
    for order, label in items:
        merged.setdefault(order, []).append(label)
    return [ExpectedOrder(float(o), " = ".join(labels)) for o, labels in sorted(merged.items())]


@dataclass(frozen=True)
class OrderComponent:
    """One line of the order spectrum: ``A cos(order theta + phase)``."""

    order: float
    amplitude_deg: float
    phase_deg: float
    label: str = ""

    def to_dict(self) -> dict:
        """The order (an integer when whole), amplitude [deg] and [arcsec], phase [deg] and label."""
        return {
            "order": int(self.order) if float(self.order).is_integer() else self.order,
            "amplitude_deg": self.amplitude_deg,
            "amplitude_arcsec": self.amplitude_deg * ARCSEC_PER_DEG,
            "phase_deg": self.phase_deg,
            "label": self.label,
        }


@dataclass
class RigAnalysis:
    """Result of :func:`analyze_recording`. Angles in degrees.

    Attributes
    ----------
    angle_deg : ndarray
        Ring angle of the bins of the synchronous average, ``[0, 360 * period_revs)`` [deg].
    sync_te_deg : ndarray
        Synchronous average of the TE, zero mean [deg].
    orders_all, amplitude_deg, phase_deg : ndarray
        The full order spectrum of ``sync_te_deg`` (orders per output revolution).
    orders : list of OrderComponent
        The expected orders (labelled) and the strongest others.
    te_peak_to_peak_deg, te_rms_deg : float
        Of the synchronous average [deg].
    raw_peak_to_peak_deg, raw_rms_deg : float
        Of the resampled TE over all whole revolutions, after offset (and drift) removal [deg].
    nonsync_rms_deg : float
        RMS of what does not repeat (raw minus average) [deg].
    amplitude_sigma_deg : float
        1-sigma uncertainty of an order's cosine (or sine) coefficient from the non-synchronous part,
        taken as white sample noise: ``sigma_s sqrt(2 / samples)`` [deg], ``sigma_s`` the sample-level
        RMS recovered from the resampled one.
    offset_deg : float
        The removed zero offset (mean TE) [deg], modulo one WG turn seen at the ring (``360 / i``):
        with absolute encoders the input fixes the WG angle only within a turn.
    drift_deg_per_rev : float or None
        The removed linear drift per output revolution [deg], None if not requested.
    """

    source: str
    format: str
    signed_ratio: float
    bins_per_rev: int
    period_revs: int
    revolutions: int
    angle_deg: np.ndarray
    sync_te_deg: np.ndarray
    sync_count: np.ndarray
    orders_all: np.ndarray
    amplitude_deg: np.ndarray
    phase_deg: np.ndarray
    orders: list
    te_peak_to_peak_deg: float
    te_rms_deg: float
    raw_peak_to_peak_deg: float
    raw_rms_deg: float
    nonsync_rms_deg: float
    amplitude_sigma_deg: float
    noise_floor_deg: float
    offset_deg: float
    drift_deg_per_rev: float | None
    samples: int
    duration_s: float
    sample_rate_hz: float
    speed_rpm: float
    output_speed_rpm: float
    measured_ratio: float
    input_direction: int
    sample_spacing_deg: float
    interpolation_weight: float
    torque: dict | None
    report: RepairReport
    trace_time_s: np.ndarray = field(repr=False)
    trace_te_deg: np.ndarray = field(repr=False)
    rev_te_deg: np.ndarray = field(repr=False)
    notes: list = field(default_factory=list)

    def resampling_response(self, orders):
        """Gain of the resampling at ``orders`` [-], to second order in the sample spacing.

        Linear interpolation with weight ``w`` between samples ``delta`` apart returns
        ``f + (delta^2 / 2) w (1 - w) f''``; averaged over the grid this is the gain
        ``1 - (delta^2 / 2) E[w (1 - w)] k^2`` for order ``k`` (``E = 1/6`` when the sample
        positions spread over the revolutions, the ``sinc^2`` of a triangle kernel; less when they
        repeat). Accurate where it is above about 0.9; clipped to [0, 1].
        """
        k = np.asarray(orders, float)
        delta = math.radians(self.sample_spacing_deg)
        return np.clip(1.0 - 0.5 * delta * delta * self.interpolation_weight * k * k, 0.0, 1.0)

    def amplitude_at(self, order: float) -> float:
        """Amplitude [deg] of the sinusoid of ``order`` (per output revolution)."""
        q = order * self.period_revs
        k = int(round(q))
        if abs(q - k) > 1e-9 or not 0 <= k < self.amplitude_deg.size:
            raise ConfigError(f"order={order:g}: not an order of this analysis (multiples of 1/{self.period_revs} up to {self.orders_all[-1]:g})")
        return float(self.amplitude_deg[k])

    def phase_at(self, order: float) -> float:
        """Phase [deg] of the sinusoid of ``order``: ``A cos(order theta + phase)``."""
        self.amplitude_at(order)
        return float(self.phase_deg[int(round(order * self.period_revs))])

    def plot(self, path=None):
        """TE against time, synchronous average and order spectrum [arcsec]; saved to ``path`` if given.

        Returns the Figure (:func:`swingdrive.rig.plot.plot_analysis`).
        """
        from swingdrive.rig.plot import plot_analysis

        return plot_analysis(self, path)

    def to_dict(self) -> dict:
        """The figures, the orders and the data report as JSON values (angles [deg], also [arcsec] where stated)."""
        d = {
            "source": self.source,
            "format": self.format,
            "te_peak_to_peak_deg": self.te_peak_to_peak_deg,
            "te_rms_deg": self.te_rms_deg,
            "te_peak_to_peak_arcsec": self.te_peak_to_peak_deg * ARCSEC_PER_DEG,
            "te_rms_arcsec": self.te_rms_deg * ARCSEC_PER_DEG,
            "orders": [o.to_dict() for o in self.orders],
            "raw_peak_to_peak_deg": self.raw_peak_to_peak_deg,
            "raw_rms_deg": self.raw_rms_deg,
            "nonsync_rms_deg": self.nonsync_rms_deg,
            "amplitude_sigma_deg": self.amplitude_sigma_deg,
            "noise_floor_deg": self.noise_floor_deg,
            "offset_deg": self.offset_deg,
            "drift_deg_per_rev": self.drift_deg_per_rev,
            "revolutions": self.revolutions,
            "period_revs": self.period_revs,
            "bins_per_rev": self.bins_per_rev,
            "samples": self.samples,
            "duration_s": self.duration_s,
            "sample_rate_hz": self.sample_rate_hz,
            "input_speed_rpm": self.speed_rpm,
            "output_speed_rpm": self.output_speed_rpm,
            "signed_ratio": self.signed_ratio,
            "measured_ratio": self.measured_ratio,
            "input_direction": self.input_direction,
            "torque_Nm": self.torque,
            "data": self.report.to_dict(),
            "notes": list(self.notes),
        }
        return d


class _Accumulator:
    """Streams clean chunks into the uniform-angle TE grid (one float64 per grid point)."""

    def __init__(self, rec: Recording, design: Design, bins_per_rev: int | None):
        self.rec = rec
        self.design = design
        self.signed_ratio = float(design.signed_ratio)
        self.i = abs(self.signed_ratio)
        self.s = 1.0 if self.signed_ratio > 0 else -1.0
        self.period_revs = hunting_revolutions(design)
        self.bins_req = bins_per_rev
        self.parts: list[np.ndarray] = []
        # one float64 per grid point; preallocated when the row count is known (Parquet), since
        # there are at most as many grid points as samples (bins_per_rev <= samples per revolution)
        self.buffer = None
        self.n_next = 0
        self.carry = None
        self.first = None
        self.last = None
        self.trace_t: list[np.ndarray] = []
        self.trace_te: list[np.ndarray] = []
        self.trace_done = False
        self.torque = [0, 0.0, 0.0, math.inf, -math.inf]  # n, sum, sumsq, min, max
        self.samples = 0
        self.gap_points = 0
        self.ratio_checked = False
        self.weight_wq = 0.0  # sum over grid points of w (1 - w): the interpolation's smoothing and variance

    def _start(self, c):
        rec = self.rec
        self.d_in = float(rec.input_direction)
        self.q = self.d_in * self.s  # sense in which the nominal ring angle advances
        step_in = abs(np.median(np.diff(c.input_deg))) if c.input_deg.size > 1 else 1.0
        per_rev = 360.0 * self.i / max(step_in, 1e-300)  # samples per output revolution
        if self.bins_req is None:
            n = 1 << int(math.floor(math.log2(max(per_rev, 2.0))))
            self.N = int(min(MAX_BINS_PER_REV, max(MIN_BINS_PER_REV, n)))
        else:
            self.N = int(self.bins_req)
        self.P = self.N * self.period_revs
        self.samples_per_rev = per_rev
        total = self.rec.total_rows
        if total and self.N <= per_rev:
            self.buffer = np.empty(int(total * 1.01) + 16)
        self.delta = 360.0 / self.N  # ring angle per bin [deg]
        self.dphi = self.delta * self.i  # input angle per bin [deg]
        eta0 = float(c.output_deg[0])
        self.k0 = math.ceil(eta0 / self.delta) if self.q > 0 else math.floor(eta0 / self.delta)
        self.g0 = self.d_in * float(c.input_deg[0]) + abs(self.k0 * self.delta - eta0) * self.i
        self.first = (float(c.time_s[0]), float(c.input_deg[0]), float(c.output_deg[0]))
        self.r0 = eta0 - float(c.input_deg[0]) / self.signed_ratio  # raw eta - phi/(s i) at the grid origin
        self.t_start = float(c.time_s[0])

    def _check_ratio(self, final: bool):
        t0, in0, out0 = self.first
        t1, in1, out1 = self.last
        d_out = out1 - out0
        d_in = in1 - in0
        if not final and abs(d_out) < 10.0:
            return
        self.ratio_checked = True
        rec = self.rec
        if d_out == 0.0:
            raise DataError(f"{rec.path}: the output angle {rec.output_col} does not change while the input turns {abs(d_in):.6g} deg: the output encoder is not read, or the drive slips")
        measured = d_in / d_out
        self.measured_ratio = measured
        want = self.signed_ratio
        if abs(measured / want - 1.0) > RATIO_TOLERANCE:
            if abs(measured / -want - 1.0) <= RATIO_TOLERANCE:
                hint = "the output encoder counts the other way round: pass --invert-output"
            elif abs(measured * want - 1.0) <= RATIO_TOLERANCE or abs(measured * want + 1.0) <= RATIO_TOLERANCE:
                hint = "input and output columns look swapped"
            else:
                hint = "wrong --config, wrong columns, or wrong --input-lines/--output-lines"
            raise DataError(
                f"{rec.path}: the recording's ratio input/output = {measured:.6g} does not match the design's signed "
                f"ratio {want:g} within {100 * RATIO_TOLERANCE:g} %: {hint}"
            )

    def feed(self, c):
        if self.first is None:
            self._start(c)
        self.samples += c.time_s.size
        self.last = (float(c.time_s[-1]), float(c.input_deg[-1]), float(c.output_deg[-1]))
        if not self.ratio_checked:
            self._check_ratio(final=False)
        if c.torque_Nm is not None:
            tq = c.torque_Nm[np.isfinite(c.torque_Nm)]
            if tq.size:
                acc = self.torque
                acc[0] += tq.size
                acc[1] += float(tq.sum())
                acc[2] += float(np.dot(tq, tq))
                acc[3] = min(acc[3], float(tq.min()))
                acc[4] = max(acc[4], float(tq.max()))
        phi = self.d_in * c.input_deg
        te = te_from_angles(c.input_deg, c.output_deg, self.signed_ratio, self.d_in)
        t = c.time_s
        gap_after = np.zeros(phi.size, bool)  # interval j -> j+1 is a gap
        gap_after[:-1] = c.gap_before[1:]
        if self.carry is not None:
            cp, cte, ct = self.carry
            phi = np.concatenate(([cp], phi))
            te = np.concatenate(([cte], te))
            t = np.concatenate(([ct], t))
            gap_after = np.concatenate(([bool(c.gap_before[0])], gap_after))
        self.carry = (phi[-1], te[-1], t[-1])
        if phi.size < 2:
            return
        n_hi = math.floor((phi[-1] - self.g0) / self.dphi)
        if n_hi < self.n_next:
            return
        n = np.arange(self.n_next, n_hi + 1)
        grid = self.g0 + n * self.dphi
        self.n_next = n_hi + 1
        idx = np.searchsorted(phi, grid, side="right") - 1
        np.clip(idx, 0, phi.size - 2, out=idx)
        p0 = phi[idx]
        span = phi[idx + 1] - p0
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.where(span > 0, (grid - p0) / span, 0.0)
        te0 = te[idx]
        out = te0 + w * (te[idx + 1] - te0)
        self.weight_wq += float(np.dot(w, 1.0 - w))
        bad = gap_after[idx]
        if bad.any():
            out[bad] = np.nan
            self.gap_points += int(np.count_nonzero(bad))
        if self.buffer is not None and n_hi < self.buffer.size:
            self.buffer[n[0] : n_hi + 1] = out
        else:
            if self.buffer is not None:  # more points than foreseen: fall back to a list of parts
                self.parts = [self.buffer[: n[0]].copy()]
                self.buffer = None
            self.parts.append(out)
        if not self.trace_done:
            tg = t[idx] + w * (t[idx + 1] - t[idx])
            keep = tg <= self.t_start + TRACE_SECONDS
            self.trace_t.append(tg[keep])
            self.trace_te.append(out[keep])
            self.trace_done = not keep.all()

    def finish(self, drift: bool, top: int) -> RigAnalysis:
        """The synchronous average, its statistics and order spectrum (module docstring), step by step."""
        rec = self.rec
        if self.first is None:
            raise DataError(f"{rec.path}: no usable data")
        self._check_ratio(final=True)
        te_all = self._take_grid()
        M = self._whole_periods(te_all.size)
        rec.report.gap_points_excluded = self.gap_points
        mat = te_all[: M * self.P].reshape(M, self.P)
        has_nan = bool(self.gap_points)
        mean = np.nanmean if has_nan else np.mean
        line = None
        if drift:
            if M < 2:
                raise DataError(f"{rec.path}: drift removal needs at least 2 whole output revolutions, the recording has {M}")
            line = remove_linear_drift(mat, mean)
        avg_c, count_c = self._bin_average(mat, has_nan, mean)
        offset, offset_wrapped, shift = self._zero_offset(avg_c, line, M)
        avg_c = avg_c - offset
        mat -= offset
        raw = raw_statistics(mat, avg_c, has_nan)
        avg, count, revs, shift = self._ring_order(avg_c, count_c, mat, shift)
        t0, in0, _ = self.first
        t1, in1, _ = self.last
        step_mean = abs(in1 - in0) / max(1, self.samples - 1)  # input angle between samples [deg]
        spacing = step_mean / self.i  # ring angle between samples [deg]
        e_w = self.weight_wq / max(1, self.n_next)
        orders_all, amp, phase, resolved = order_spectrum(avg, self.period_revs, shift, spacing, e_w)
        nonsync_rms = math.sqrt(raw["nss"] / raw["cnt"])
        samples_used = raw["cnt"] * self.dphi / step_mean if step_mean > 0 else raw["cnt"]  # over the averaged span
        notes = []
        orders, nyquist_order = self._listed_orders(orders_all, amp, phase, resolved, top, notes)
        noise_floor = float(np.median(amp[1 : max(2, int(nyquist_order * self.period_revs))]))
        duration = t1 - t0
        notes.extend(self._notes(M, te_all.size))
        tt = np.concatenate(self.trace_t) if self.trace_t else np.empty(0)
        ta = np.concatenate(self.trace_te) if self.trace_te else np.empty(0)
        return RigAnalysis(
            source=str(rec.path),
            format=rec.format,
            signed_ratio=self.signed_ratio,
            bins_per_rev=self.N,
            period_revs=self.period_revs,
            revolutions=M * self.period_revs,
            angle_deg=np.arange(self.P) * self.delta + shift,
            sync_te_deg=avg,
            sync_count=count,
            orders_all=orders_all,
            amplitude_deg=amp,
            phase_deg=phase,
            orders=orders,
            te_peak_to_peak_deg=float(avg.max() - avg.min()),
            te_rms_deg=float(np.sqrt(np.mean(avg * avg))),
            raw_peak_to_peak_deg=raw["hi"] - raw["lo"],
            raw_rms_deg=math.sqrt(raw["ssq"] / raw["cnt"]),
            nonsync_rms_deg=nonsync_rms,
            amplitude_sigma_deg=coefficient_sigma(nonsync_rms, samples_used, e_w),
            noise_floor_deg=noise_floor,
            offset_deg=offset_wrapped,
            drift_deg_per_rev=None if line is None else float(line[1]) / self.period_revs,
            samples=self.samples,
            duration_s=duration,
            sample_rate_hz=1.0 / rec.dt_nominal,
            speed_rpm=abs(in1 - in0) / duration / 6.0 if duration > 0 else float("nan"),
            output_speed_rpm=abs(in1 - in0) / self.i / duration / 6.0 if duration > 0 else float("nan"),
            measured_ratio=self.measured_ratio,
            input_direction=int(self.d_in),
            sample_spacing_deg=spacing,
            interpolation_weight=e_w,
            torque=self._torque_summary(),
            report=rec.report,
            trace_time_s=tt - self.t_start,
            trace_te_deg=ta - offset,
            rev_te_deg=revs,
            notes=notes,
        )

    def _take_grid(self) -> np.ndarray:
        """The resampled TE of every grid point so far [deg] (the buffers are released)."""
        if self.buffer is not None:
            te_all = self.buffer[: self.n_next]
        else:
            te_all = np.concatenate(self.parts) if self.parts else np.empty(0)
        self.parts, self.buffer = [], None
        return te_all

    def _whole_periods(self, points: int) -> int:
        """Whole periods (output revolutions, or hunting periods) among ``points`` grid points; at least 1."""
        M = points // self.P
        if M < 1:
            _, in0, _ = self.first
            _, in1, _ = self.last
            revs_covered = abs(in1 - in0) / (360.0 * self.i)
            what = "output revolution" if self.period_revs == 1 else f"hunting period ({self.period_revs} output revolutions)"
            raise DataError(
                f"{self.rec.path}: the recording covers {revs_covered:.3g} output revolutions (the input turned "
                f"{abs(in1 - in0):.6g} deg, i = {self.i:g}); a synchronous average needs at least one whole {what}"
            )
        return M

    def _bin_average(self, mat, has_nan: bool, mean):
        """Mean [deg] and number of periods of each bin (grid order); every bin needs data."""
        M, P = mat.shape
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # an all-NaN bin is reported just below
            avg_c = mean(mat, axis=0)
            count_c = (M - np.isnan(mat).sum(axis=0)) if has_nan else np.full(P, M)
        if np.any(count_c == 0):
            k = int(np.flatnonzero(count_c == 0)[0])
            raise DataError(
                f"{self.rec.path}: gaps in the recording leave {int(np.sum(count_c == 0))} of {P} angle bins without data "
                f"(first at ring angle {((self.k0 + self.q * k) % P) * self.delta:.4g} deg); record more revolutions"
            )
        return avg_c, count_c

    def _zero_offset(self, avg_c, line, M: int):
        """``(offset, offset_wrapped, shift)``: the mean TE removed [deg], it modulo one WG turn seen at the
        ring [deg], and the shift of the bins to the ring angle read from the input [deg of ring angle]."""
        offset = float(avg_c.mean())
        # The grid was anchored on the first output reading, which carries that sample's TE and the
        # encoders' zero offset. The ring angle of the bins is taken from the input encoder instead,
        # theta = phi / (s i) + c, with c the whole number of WG turns (360 / (s i) each) nearest to
        # the mean of eta - phi / (s i): the input fixes the WG frame within a turn, the output
        # resolves the turn. Shift the bins by the difference and correct the phases accordingly.
        line_mean = float(line[0] + line[1] * (M - 1) / 2.0) if line is not None else 0.0
        turn = 360.0 / self.signed_ratio
        mean_r = self.q * (offset + line_mean)
        c_int = turn * round(mean_r / turn)
        shift = c_int - self.r0  # [deg of ring angle]
        offset_wrapped = self.q * (mean_r - c_int)
        return offset, offset_wrapped, shift

    def _ring_order(self, avg_c, count_c, mat, shift: float):
        """The bins re-indexed from grid order to ring angle starting near 0: ``(avg, count, revs, shift)``,
        ``revs`` the first ``TRACE_REVOLUTIONS`` periods (float32) and ``shift`` what remains [deg]."""
        P = self.P
        order_idx = (self.k0 + int(self.q) * np.arange(P)) % P  # bin of each column
        n_roll = int(round(shift / self.delta))
        order_idx = (order_idx + n_roll) % P  # bins re-indexed so that the ring angles start near 0
        shift -= n_roll * self.delta
        avg = np.empty(P)
        avg[order_idx] = avg_c
        count = np.empty(P, dtype=int)
        count[order_idx] = count_c
        revs = np.full((min(mat.shape[0], TRACE_REVOLUTIONS), P), np.nan, dtype=np.float32)
        revs[:, order_idx] = mat[: revs.shape[0]]
        return avg, count, revs, shift

    def _listed_orders(self, orders_all, amp, phase, resolved, top: int, notes: list):
        """The expected orders (labelled; a note for each above the resolved ones) and the ``top`` strongest
        others, and the highest order resolved [per output revolution]."""
        nyquist_order = min(orders_all[-1], self.samples_per_rev / 2.0, float(orders_all[resolved][-1]))
        listed = {}
        for eo in expected_orders(self.design):
            q = eo.order * self.period_revs
            if eo.order <= nyquist_order and abs(q - round(q)) < 1e-9:
                k = int(round(q))
                listed[k] = eo.label
            else:
                notes.append(f"order {eo.order:g} ({eo.label}) lies above the resolved orders (up to {nyquist_order:g}): sample faster")
        others = [k for k in np.argsort(amp[1:])[::-1] + 1 if k not in listed and orders_all[k] <= nyquist_order][: max(0, top)]
        for k in others:
            listed[int(k)] = ""
        orders = [
            OrderComponent(float(orders_all[k]), float(amp[k]), float(phase[k]), listed[k])
            for k in sorted(listed)
        ]
        return orders, nyquist_order

    def _torque_summary(self) -> dict | None:
        """Mean, std, min and max of the torque [N m], or None without a torque column."""
        if not self.torque[0]:
            return None
        n_t, s1, s2, tmin, tmax = self.torque
        m_t = s1 / n_t
        return {"mean": m_t, "std": math.sqrt(max(0.0, s2 / n_t - m_t * m_t)), "min": tmin, "max": tmax}

    def _notes(self, M: int, points: int) -> list[str]:
        """Notes on the sampling, the sense of rotation, the output sign and the revolutions left out."""
        notes = []
        if self.samples_per_rev < self.N:
            notes.append(f"{self.samples_per_rev:.0f} samples per output revolution against {self.N} bins: bins are interpolated")
        if self.d_in < 0:
            notes.append("the input turned clockwise (negative); the TE sign still means output ahead in its direction of rotation")
        if self.rec.opts.invert_output:
            notes.append("output angle negated (--invert-output)")
        if M * self.P < points:
            notes.append(f"{(points - M * self.P) / self.N:.3g} output revolution(s) at the end left out (not a whole period)")
        return notes


def analyze_recording(
    recording: Recording,
    design: Design = PAPER_DESIGN,
    *,
    drift: bool = False,
    bins_per_rev: int | None = None,
    top: int = DEFAULT_TOP_ORDERS,
    progress: bool = False,
) -> RigAnalysis:
    """Measured TE of a rig recording: synchronous average, statistics and order spectrum.

    Parameters
    ----------
    recording : Recording
        From :func:`~swingdrive.rig.io.open_recording` or :meth:`Recording.from_arrays`; read once.
    design : Design
        Gives the signed ratio and the expected orders (default: the paper's drive).
    drift : bool
        Also remove a linear drift (estimated from whole-revolution means).
    bins_per_rev : int, optional
        Resampling points per output revolution [-]; default: the largest power of two not above
        the samples per output revolution (at least 64, at most 65536).
    top : int
        How many of the strongest unexpected orders to list besides the expected ones.
    progress : bool
        Show a progress bar on stderr (only when it is a terminal).

    Returns
    -------
    RigAnalysis

    Raises
    ------
    DataError
        Unusable data (see :mod:`swingdrive.rig.io`), a ratio that does not match the design, less
        than one whole output revolution, gaps that leave an angle without data.
    """
    if bins_per_rev is not None and (not is_real(bins_per_rev) or not float(bins_per_rev).is_integer()
                                     or not 8 <= bins_per_rev <= MAX_BINS_PER_REV):
        raise ConfigError(f"bins_per_rev={bins_per_rev!r}: must be an integer from 8 to {MAX_BINS_PER_REV}")
    acc = _Accumulator(recording, design, bins_per_rev)
    for chunk in recording.chunks(progress=progress, desc="rig analyze"):
        acc.feed(chunk)
    return acc.finish(drift=drift, top=top)


def analyze_file(path, design: Design = PAPER_DESIGN, options: ReadOptions | None = None, **kwargs) -> RigAnalysis:
    """:func:`analyze_recording` of a file (CSV, CSV.gz or Parquet); see :func:`~swingdrive.rig.io.open_recording`."""
    return analyze_recording(open_recording(path, options), design, **kwargs)


def analyze_arrays(time_s, input_deg, output_deg, design: Design = PAPER_DESIGN, *, torque_Nm=None, options: ReadOptions | None = None, **kwargs) -> RigAnalysis:
    """:func:`analyze_recording` of in-memory arrays (time [s], cumulative or wrapped angles [deg])."""
    rec = Recording.from_arrays(time_s=time_s, input_deg=input_deg, output_deg=output_deg, torque_Nm=torque_Nm, options=options)
    return analyze_recording(rec, design, **kwargs)
