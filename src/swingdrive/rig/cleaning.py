"""Cleaning a rig recording: raw batches checked, repaired and unwrapped into cumulative angles.

:mod:`swingdrive.rig.sources` delivers the raw columns of a recording batch by batch;
:class:`Recording` turns them into a stream of :class:`Chunk` objects with *cumulative* angles in
degrees in each encoder's own sense and frame (the first sample keeps its absolute reading, so the
encoder's zero is preserved), and fills a :class:`RepairReport` with everything it repaired (the table
of problems and what happens to each is in :mod:`swingdrive.rig.io`). Each batch goes through the same
steps, in this order:

1. rows with a missing or non-finite time or angle are dropped (counted);
2. encoder counts must be whole numbers;
3. time must not run backwards; a repeated timestamp drops the later row (counted);
4. from the first rows, the nominal sample period and both speeds are estimated (median steps);
5. each angle is unwrapped against the expected step ``speed x dt`` [deg], not the bare ``+-180 deg``
   rule, so a gap in the data does not lose whole turns as long as the speed is steady; a counter
   overflow of ``2**bits`` counts is recognised from the jump size; a step far from the expected one is
   an error (a glitch, wrong encoder lines);
6. the input must turn steadily one way, and no time step may bridge more than ``MAX_STEP_TURNS``
   input turns (a corrupt timestamp);
7. steps longer than ``gap_factor`` nominal periods are marked as gaps (the analysis excludes them);
8. the speeds, last readings and cumulative angles are carried into the next batch.

Row numbers in messages count data rows from 1 (the header line is not counted).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from typing import Iterator

import numpy as np

from swingdrive.exceptions import DataError
from swingdrive.rig.sources import COUNTER_BITS, ArraySource, Encoder, ReadOptions, closest_hint, needed_columns

MAX_STEP_TURNS = 1e5  # input turns one time step may bridge; beyond, the timestamp is corrupt, not a pause
MAX_STEP_DEG = 90.0  # the angle may advance at most 90 deg per sample, else unwrapping is ambiguous.
JUMP_TOLERANCE_DEG = 45.0  # a step this far from speed x dt is a glitch, not rotation.
MIN_FIRST_ROWS = 64  # rows needed to estimate the sample period and the speeds.


@dataclass
class RepairReport:
    """What was wrong with a recording and what was done about it (nothing is silent)."""

    rows_read: int = 0
    rows_used: int = 0
    nan_rows: int = 0
    first_nan_row: int | None = None
    duplicate_rows: int = 0
    conflicting_duplicates: int = 0
    first_duplicate_row: int | None = None
    gaps: int = 0
    longest_gap_s: float = 0.0
    first_gap_time_s: float | None = None
    gap_points_excluded: int = 0  # filled in by the analysis
    wraps: dict = field(default_factory=lambda: {"input": 0, "output": 0})
    overflows: dict = field(default_factory=lambda: {"input": 0, "output": 0})
    counter_bits: dict = field(default_factory=lambda: {"input": None, "output": None})
    notes: list = field(default_factory=list)

    @property
    def repaired(self) -> bool:
        """True when anything was repaired: rows dropped, gaps in time, counter overflows."""
        return bool(self.nan_rows or self.duplicate_rows or self.gaps or any(self.overflows.values()))

    def lines(self) -> list[str]:
        """Human-readable sentences, one per repair or note."""
        out = []
        if self.nan_rows:
            out.append(f"dropped {self.nan_rows} row(s) with a missing or non-finite value (first at data row {self.first_nan_row})")
        if self.duplicate_rows:
            conflict = f", {self.conflicting_duplicates} of them with different angles" if self.conflicting_duplicates else ""
            out.append(
                f"dropped {self.duplicate_rows} row(s) repeating the previous timestamp{conflict} "
                f"(first at data row {self.first_duplicate_row}); the first row of each timestamp is kept"
            )
        if self.gaps:
            out.append(
                f"{self.gaps} gap(s) in time, longest {self.longest_gap_s:.6g} s (first at t = {self.first_gap_time_s:.6g} s); "
                f"{self.gap_points_excluded} resampled point(s) inside gaps excluded from the averages"
            )
        for side in ("input", "output"):
            if self.overflows[side]:
                out.append(
                    f"{side} counter overflowed {self.overflows[side]} time(s) "
                    f"({self.counter_bits[side]}-bit counter), unwrapped"
                )
        out.extend(self.notes)
        return out

    def to_dict(self) -> dict:
        """The counts and the repair sentences (:meth:`lines`) as JSON values."""
        return {
            "rows_read": self.rows_read,
            "rows_used": self.rows_used,
            "nan_rows": self.nan_rows,
            "duplicate_rows": self.duplicate_rows,
            "conflicting_duplicates": self.conflicting_duplicates,
            "gaps": self.gaps,
            "longest_gap_s": self.longest_gap_s,
            "gap_points_excluded": self.gap_points_excluded,
            "wraps": dict(self.wraps),
            "overflows": dict(self.overflows),
            "counter_bits": dict(self.counter_bits),
            "repairs": self.lines(),
        }


@dataclass
class Chunk:
    """A cleaned piece of a recording.

    Attributes
    ----------
    time_s : ndarray
        Sample times [s], strictly increasing across chunks.
    input_deg, output_deg : ndarray
        Cumulative encoder angles [deg], each in its encoder's sense and frame.
    torque_Nm : ndarray or None
        Torque [N m] (may contain NaN where the torque alone was missing).
    gap_before : ndarray of bool
        True where the step from the previous sample is a gap.
    first_row : int
        1-based data row of the first raw row of this chunk.
    """

    time_s: np.ndarray
    input_deg: np.ndarray
    output_deg: np.ndarray
    torque_Nm: np.ndarray | None
    gap_before: np.ndarray
    first_row: int



class _Angle:
    """Unwrapping state of one encoder channel."""

    def __init__(self, side: str, column: str, encoder: Encoder, sign: float):
        self.side, self.column, self.encoder, self.sign = side, column, encoder, sign
        self.last_raw = None  # last raw value (deg or counts)
        self.last_cum = None  # last cumulative angle [deg]
        self.speed = None  # [deg/s]
        self.bits = encoder.counter_bits

    def steps(self, raw, dt, rows, report: RepairReport, path):
        """Unwrapped steps [deg] between consecutive samples (the first against the carried one)."""
        enc = self.encoder
        prev = np.concatenate(([self.last_raw], raw)) if self.last_raw is not None else raw
        d = np.diff(prev)
        if self.last_raw is None:
            rows = rows[1:]
        expected = self.speed * dt  # [deg]
        if enc.is_counts:
            cpr = enc.counts_per_rev
            exp_counts = expected * cpr / 360.0
            if self.bits is None:
                resid = np.abs(d - exp_counts)
                odd = np.flatnonzero(resid > cpr / 8.0)
                for k in odd:
                    off = resid[k]
                    # A wrap of a per-revolution counter (a multiple of cpr) is handled by the 360 deg rule.
                    if abs(off / cpr - round(off / cpr)) * cpr < cpr / 8.0 and round(off / cpr) >= 1:
                        continue
                    b = int(round(math.log2(off))) if off > 0 else 0
                    if b in COUNTER_BITS and abs(off - 2.0**b) < min(cpr / 8.0, 2.0 ** (b - 2)):
                        self.bits = b
                        report.counter_bits[self.side] = b
                        break
            if self.bits is not None:
                m = 2.0**self.bits
                n_wrap = np.round((d - exp_counts) / m)
                if np.any(n_wrap):
                    report.overflows[self.side] += int(np.count_nonzero(n_wrap))
                    report.counter_bits[self.side] = self.bits
                    d = d - m * n_wrap
            d = d * (360.0 / cpr)
        d = d * self.sign
        turns = np.round((expected - d) / 360.0)
        if np.any(turns):
            report.wraps[self.side] += int(np.count_nonzero(turns))
            d = d + 360.0 * turns
        bad = np.flatnonzero(np.abs(d - expected) > JUMP_TOLERANCE_DEG)
        if bad.size:
            k = bad[0]
            hint = (
                f"a glitch, a counter overflow not recognised, or wrong --{self.side}-lines"
                if enc.is_counts
                else "a glitch in the data, or a wrong column"
            )
            raise DataError(
                f"{path}: {self.column} jumps by {d[k]:.6g} deg at data row {rows[k]}, expected about "
                f"{expected[k]:.6g} deg from the speed and the time step (at most {JUMP_TOLERANCE_DEG:g} deg off): {hint}"
            )
        return d

    def first_value(self, raw0) -> float:
        if self.encoder.is_counts:
            return float(raw0) * 360.0 / self.encoder.counts_per_rev * self.sign
        return float(raw0) * self.sign


@dataclass
class _Rows:
    """The rows of one raw batch still in use: data row numbers (from 1), time [s], raw angles, torque."""

    rows: np.ndarray
    t: np.ndarray
    a_in: np.ndarray
    a_out: np.ndarray
    torque: np.ndarray | None

    def keep(self, mask) -> None:
        """Keep only the rows where ``mask`` is true."""
        self.t, self.a_in, self.a_out, self.rows = self.t[mask], self.a_in[mask], self.a_out[mask], self.rows[mask]
        if self.torque is not None:
            self.torque = self.torque[mask]


class Recording:
    """A rig recording opened for chunked reading.

    Use :func:`~swingdrive.rig.io.open_recording` (file) or :meth:`from_arrays` (in memory). Iterating
    :meth:`chunks` reads the data once, cleans and unwraps it (the steps of the module docstring) and
    fills :attr:`report`.
    """

    def __init__(self, source, opts: ReadOptions):
        self.source = source
        self.opts = opts
        self.report = RepairReport()
        self.path = source.path
        self.format = source.format
        self.time_col = opts.time_col
        self.input_col = opts.input_name
        self.output_col = opts.output_name
        tc = opts.torque_col or ("torque_Nm" if "torque_Nm" in source.names else None)
        self.torque_col = tc if tc in source.columns else None
        self.dt_nominal = None
        self.input_direction = None
        self._used = False

    # -- construction --
    @classmethod
    def from_arrays(cls, *, time_s=None, input_deg=None, output_deg=None, torque_Nm=None, options: ReadOptions | None = None, **columns):
        """A recording from arrays (canonical names, or any names mapped through ``options``)."""
        opts = options or ReadOptions()
        arrays = {}
        for name, value in (("time_s", time_s), ("input_deg", input_deg), ("output_deg", output_deg), ("torque_Nm", torque_Nm)):
            if value is not None:
                arrays[name] = value
        arrays.update({k: v for k, v in columns.items() if v is not None})
        needed = needed_columns(opts)
        for name in needed:
            if name not in arrays:
                raise DataError(f"arrays: missing column {name!r}{closest_hint(name, list(arrays))}; columns given: {', '.join(arrays) or '(none)'}")
        if opts.torque_col and opts.torque_col not in arrays:
            raise DataError(f"arrays: missing torque column {opts.torque_col!r}")
        return cls(ArraySource(arrays, opts), opts)

    @property
    def total_rows(self):
        """Rows of the recording when known before reading (Parquet, arrays), else None (CSV)."""
        return self.source.total_rows

    # -- reading --
    def chunks(self, progress: bool = False, desc: str = "reading") -> Iterator[Chunk]:
        """Clean chunks in order; raises :class:`DataError` on unusable data."""
        if self._used:
            raise RuntimeError("a Recording can be read once; open it again")
        self._used = True
        from tqdm import tqdm

        unit_bytes = self.source.format == "csv"
        total = self.source.size_bytes if unit_bytes else self.source.total_rows
        bar = tqdm(
            total=total,
            unit="B" if unit_bytes else " rows",
            unit_scale=True,
            desc=desc,
            file=sys.stderr,
            disable=not (progress and sys.stderr.isatty()),
            leave=False,
        )
        opts = self.opts
        sign_out = -1.0 if opts.invert_output else 1.0
        self._in = _Angle("input", self.input_col, opts.input_encoder, 1.0)
        self._out = _Angle("output", self.output_col, opts.output_encoder, sign_out)
        self._t_last = None
        row0 = 1
        done = 0
        try:
            for raw in self._rebatch(self.source.batches()):
                n = len(raw[self.input_col])
                chunk = self._clean(raw, row0)
                row0 += n
                new = self.source.bytes_done if unit_bytes else row0 - 1
                bar.update(max(0, new - done))
                done = new
                if chunk is not None:
                    yield chunk
        finally:
            bar.close()
        r = self.report
        if r.rows_read == 0:
            raise DataError(f"{self.path}: the recording holds no data rows")
        if r.rows_used < 2:
            raise DataError(f"{self.path}: only {r.rows_used} usable row(s) of {r.rows_read}; a recording needs at least 2")
        bad = r.nan_rows + r.duplicate_rows
        if bad > opts.max_bad_fraction * r.rows_read:
            raise DataError(
                f"{self.path}: {bad} of {r.rows_read} rows ({100.0 * bad / r.rows_read:.3g} %) are unusable "
                f"(missing values or repeated timestamps), more than max_bad_fraction={opts.max_bad_fraction:g}"
            )

    def _rebatch(self, batches):
        """Merge the first batches until the sample period and speeds can be estimated."""
        first = []
        n = 0
        it = iter(batches)
        for raw in it:
            first.append(raw)
            n += len(raw[self.input_col])
            if n >= MIN_FIRST_ROWS:
                break
        if first:
            yield {k: np.concatenate([b[k] for b in first]) for k in first[0]}
        yield from it

    def _clean(self, raw: dict, row0: int) -> Chunk | None:
        """One raw batch through the cleaning steps (module docstring); None when no row is left."""
        b = self._batch(raw, row0)
        self._drop_missing(b)
        self._check_counts(b)
        if b.t.size == 0:
            return None
        steps = self._time_steps(b)
        if steps is None:
            return None
        tt, dt = steps
        first = self._t_last is None
        if first:
            if b.t.size < 2:
                return None  # a lone usable row before the next chunk: nothing to estimate from
            self._init_estimates(b.t, b.a_in, b.a_out, dt, b.rows)
        d_in = self._in.steps(b.a_in, dt, b.rows, self.report, self.path)
        d_out = self._out.steps(b.a_out, dt, b.rows, self.report, self.path)
        self._check_input_steps(b, tt, dt, d_in, first)
        if first:
            c_in = self._in.first_value(b.a_in[0]) + np.concatenate(([0.0], np.cumsum(d_in)))
            c_out = self._out.first_value(b.a_out[0]) + np.concatenate(([0.0], np.cumsum(d_out)))
            step_dt = np.concatenate(([0.0], dt))
        else:
            c_in = self._in.last_cum + np.cumsum(d_in)
            c_out = self._out.last_cum + np.cumsum(d_out)
            step_dt = dt
        gap = self._mark_gaps(b.t, step_dt)
        self._carry(b, c_in, c_out, first)
        self.report.rows_used += b.t.size
        return Chunk(b.t, c_in, c_out, b.torque, gap, int(row0))

    def _batch(self, raw: dict, row0: int) -> _Rows:
        """The batch's rows, with their data row numbers and times [s] (from the rate without a time column)."""
        a_in = raw[self.input_col]
        n = len(a_in)
        rows = row0 + np.arange(n)
        self.report.rows_read += n
        t = (rows - 1) / self.opts.sample_rate_hz if self.time_col is None else raw[self.time_col]
        torque = raw.get(self.torque_col) if self.torque_col else None
        return _Rows(rows, t, a_in, raw[self.output_col], torque)

    def _drop_missing(self, b: _Rows) -> None:
        """Drop the rows with a missing or non-finite time or angle (a missing torque alone stays NaN)."""
        r = self.report
        ok = np.isfinite(b.t) & np.isfinite(b.a_in) & np.isfinite(b.a_out)
        if not ok.all():
            k = np.flatnonzero(~ok)
            if r.first_nan_row is None:
                r.first_nan_row = int(b.rows[k[0]])
            r.nan_rows += k.size
            b.keep(ok)

    def _check_counts(self, b: _Rows) -> None:
        """Encoder counts must be whole numbers."""
        opts = self.opts
        for side, col, arr, enc in (("input", self.input_col, b.a_in, opts.input_encoder), ("output", self.output_col, b.a_out, opts.output_encoder)):
            if enc.is_counts and arr.size and not np.all(arr == np.round(arr)):
                k = np.flatnonzero(arr != np.round(arr))[0]
                raise DataError(
                    f"{self.path}: {col} = {arr[k]:.9g} at data row {b.rows[k]} is not a whole number of counts; "
                    f"encoder counts must be integers (drop --{side}-lines if the column is in degrees)"
                )

    def _time_steps(self, b: _Rows):
        """``(tt, dt)``: the times from the carried one and their steps [s], after refusing time running
        backwards and dropping the later rows of repeated timestamps; None when no row is left."""
        r = self.report
        tt = np.concatenate(([self._t_last], b.t)) if self._t_last is not None else b.t
        dt_all = np.diff(tt)
        off = 1 if self._t_last is not None else 0  # dt_all[k - off] is the step into sample k
        back = np.flatnonzero(dt_all < 0)
        if back.size:
            k = back[0] + (1 - off)
            prev = tt[back[0]]
            raise DataError(
                f"{self.path}: time runs backwards at data row {b.rows[k]} ({self.time_col or 'time'} = {b.t[k]:.9g} s after "
                f"{prev:.9g} s); a recording must be in time order (sort it, or split it where the clock restarted)"
            )
        dup = np.flatnonzero(dt_all == 0)
        if dup.size:
            k = dup + (1 - off)  # indices into t of the later rows of each repeated timestamp
            prev_in = np.concatenate(([self._in.last_raw], b.a_in)) if off else b.a_in
            prev_out = np.concatenate(([self._out.last_raw], b.a_out)) if off else b.a_out
            conflict = (b.a_in[k] != prev_in[dup]) | (b.a_out[k] != prev_out[dup])
            if r.first_duplicate_row is None:
                r.first_duplicate_row = int(b.rows[k[0]])
            r.duplicate_rows += k.size
            r.conflicting_duplicates += int(np.count_nonzero(conflict))
            keep = np.ones(b.t.size, bool)
            keep[k] = False
            b.keep(keep)
            if b.t.size == 0:
                return None
            tt = np.concatenate(([self._t_last], b.t)) if self._t_last is not None else b.t
            dt_all = np.diff(tt)
        return tt, dt_all

    def _check_input_steps(self, b: _Rows, tt, dt, d_in, first: bool) -> None:
        """No time step may bridge more than ``MAX_STEP_TURNS`` input turns; the input must not run backwards."""
        opts = self.opts
        rows_steps = b.rows[1:] if first else b.rows
        far = np.flatnonzero(~(np.abs(d_in) <= MAX_STEP_TURNS * 360.0))  # also NaN: a step no speed can bridge
        if far.size:
            k = far[0]
            t_prev = tt[k] if tt.size > k else float("nan")
            raise DataError(
                f"{self.path}: {opts.time_col or 'time'} jumps by {dt[k]:.6g} s at data row {rows_steps[k]} (to {t_prev + dt[k]:.6g} s): "
                f"across it the input would turn more than {MAX_STEP_TURNS:.0e} times; a corrupt timestamp? "
                f"(remove the row, or split the recording there)"
            )
        back = np.flatnonzero(d_in * self.input_direction < 0)
        if back.size:
            k = back[0]
            hint = ""
            if not opts.input_encoder.is_counts and np.nanmax(np.abs(b.a_in)) <= 2 * math.pi + 1e-6 and abs(abs(d_in[k]) - 2 * math.pi) < 0.05:
                hint = f" ({self.input_col} stays within [0, 2 pi) and falls by 2 pi: the angles look like radians; the rig needs degrees)"
            raise DataError(
                f"{self.path}: the input angle runs backwards at data row {rows_steps[k]} ({self.input_col} falls by "
                f"{abs(d_in[k]) * 3600.0:.4g} arcsec); the analysis needs the input turning steadily one way{hint}"
            )

    def _mark_gaps(self, t, step_dt) -> np.ndarray:
        """``gap[k]``: the step into sample k is longer than ``gap_factor`` nominal periods (counted)."""
        r = self.report
        gap = step_dt > self.opts.gap_factor * self.dt_nominal
        if gap.any():
            k = np.flatnonzero(gap)
            r.gaps += k.size
            r.longest_gap_s = max(r.longest_gap_s, float(step_dt[k].max()))
            if r.first_gap_time_s is None:
                r.first_gap_time_s = float(t[k[0]] - step_dt[k[0]])
        return gap

    def _carry(self, b: _Rows, c_in, c_out, first: bool) -> None:
        """Carry the speeds [deg/s] (over this batch, from its carried start), last readings and angles."""
        t = b.t
        t_start = t[0] if first else self._t_last
        span = t[-1] - t_start
        if span > 0:
            in_start = c_in[0] if first else self._in.last_cum
            out_start = c_out[0] if first else self._out.last_cum
            self._in.speed = (c_in[-1] - in_start) / span
            self._out.speed = (c_out[-1] - out_start) / span
        self._t_last = t[-1]
        self._in.last_raw, self._out.last_raw = b.a_in[-1], b.a_out[-1]
        self._in.last_cum, self._out.last_cum = c_in[-1], c_out[-1]

    def _init_estimates(self, t, a_in, a_out, dt, rows):
        path = self.path
        pos = dt[dt > 0]
        self.dt_nominal = float(np.median(pos))
        for ang, arr in ((self._in, a_in), (self._out, a_out)):
            d = np.diff(arr)
            if ang.encoder.is_counts:
                d = d * (360.0 / ang.encoder.counts_per_rev)
            d = (d * ang.sign + 180.0) % 360.0 - 180.0
            step = float(np.median(d))
            if abs(step) > MAX_STEP_DEG:
                raise DataError(
                    f"{path}: {ang.column} advances about {abs(step):.4g} deg per sample; at most {MAX_STEP_DEG:g} deg "
                    f"can be unwrapped without ambiguity: sample faster (or check --{ang.side}-lines)"
                )
            ang.speed = step / self.dt_nominal
        if self._in.speed == 0.0:
            raise DataError(f"{path}: the input angle {self.input_col} does not change over the first {t.size} rows: the rig is not turning")
        self.input_direction = 1.0 if self._in.speed > 0 else -1.0


