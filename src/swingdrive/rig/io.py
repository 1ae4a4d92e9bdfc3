"""Reading test-rig recordings: two encoder angles against time, checked, repaired and unwrapped.

The rig of Wei 2020, sect. 6 samples an input (wave generator) encoder and an output (ring) encoder
at a fixed rate. A recording is a table with the columns ``time_s``, ``input_deg`` and ``output_deg``
(each angle either wrapped to [0, 360) as an absolute encoder reports it, or cumulative) and an
optional ``torque_Nm``; or, instead of degrees, raw encoder counts (``input_counts``,
``output_counts``) with the counts per revolution given by ``lines x counts_per_line``. Column names
can be mapped. Files are CSV (optionally gzip-compressed) or Parquet and are read in chunks
(``pyarrow.csv.open_csv`` streaming, ``pyarrow.parquet.ParquetFile.iter_batches``), so a recording of
tens of millions of rows never sits in memory. The input file is only ever opened for reading.

What comes out is a stream of :class:`Chunk` objects with *cumulative* angles in degrees in each
encoder's own sense and frame (the first sample keeps its absolute reading, so the encoder's zero is
preserved). Unwrapping is done against the expected step ``speed x dt``, not the bare ``+-180 deg``
rule, so a gap in the data does not lose whole turns as long as the speed is steady.

Bad data is either repaired and reported (:class:`RepairReport`), or refused with a
:class:`~swingdrive.exceptions.DataError` that names the column, the row and the rule:

=====================================  ==============================================================
problem                                what happens
=====================================  ==============================================================
row with a missing/NaN value           row dropped, counted (error if more than ``max_bad_fraction``)
duplicate timestamp                    later row dropped, counted (conflicting angles counted apart)
time running backwards                 error: the recording must be in time order
gap (step > ``gap_factor`` x nominal)  kept; the analysis excludes resampled points inside the gap
counter overflow (counts)              detected from the jump size (2**bits), unwrapped, reported
angle wrapped at 360 deg               unwrapped, number of wraps reported
implausible jump of an angle           error (glitch, wrong ``--input-lines``, unknown overflow)
input angle running backwards          error (the rig must turn steadily one way); radians hinted
missing or misnamed column             error listing the columns present and the closest name
non-numeric value, non-integer counts  error naming the column
file not what its name claims          error (Parquet named .csv, text named .parquet, empty, ...)
fewer than 2 usable rows               error
=====================================  ==============================================================

Row numbers in messages count data rows from 1 (the header line is not counted).
"""

from __future__ import annotations

import csv
import difflib
import gzip
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from swingdrive.exceptions import ConfigError, DataError

FORMATS = ("auto", "csv", "parquet")
DEFAULT_CHUNK_ROWS = 1 << 18  # rows per chunk: 2 MB per float64 column. The cleaning and resampling
# make ~30 temporary columns per chunk, so this keeps them near 60 MB, while 40 chunks per 1e7 rows
# keep the per-chunk Python overhead negligible.
MAX_STEP_TURNS = 1e5  # input turns one time step may bridge; beyond, the timestamp is corrupt, not a pause
GAP_FACTOR = 4.0  # a time step longer than 4 nominal sample periods is a gap. Shorter holes (up to
# 3 lost samples) are bridged by the linear resampling, which then still holds the highest expected
# order of the paper's drive (order 120, ~37 samples per cycle at 20 kHz) to about 1.5 % locally.
MAX_BAD_FRACTION = 0.05  # more than 5 % unusable rows means the file is not a usable recording.
MAX_STEP_DEG = 90.0  # the angle may advance at most 90 deg per sample, else unwrapping is ambiguous.
JUMP_TOLERANCE_DEG = 45.0  # a step this far from speed x dt is a glitch, not rotation.
COUNTER_BITS = tuple(range(8, 65))  # counter widths tried when detecting an overflow.
MIN_FIRST_ROWS = 64  # rows needed to estimate the sample period and the speeds.
_PARQUET_MAGIC = b"PAR1"
_GZIP_MAGIC = b"\x1f\x8b"


@dataclass(frozen=True)
class Encoder:
    """How one angle column is stored.

    Parameters
    ----------
    lines : int or None
        ``None``: the column holds degrees. Otherwise the column holds encoder counts and
        ``lines`` is the number of grating lines (signal periods) per revolution [1/rev].
    counts_per_line : int
        Counts per line after quadrature and interpolation (e.g. 4 for plain quadrature) [-];
        counts per revolution = ``lines * counts_per_line``.
    counter_bits : int or None
        Width of the hardware counter [bit]; ``None`` detects an overflow from the jump size.
    """

    lines: int | None = None
    counts_per_line: int = 1
    counter_bits: int | None = None

    def __post_init__(self):
        if self.lines is not None and (isinstance(self.lines, bool) or int(self.lines) != self.lines or self.lines < 1):
            raise ConfigError(f"lines={self.lines!r}: encoder lines must be a positive integer")
        if isinstance(self.counts_per_line, bool) or int(self.counts_per_line) != self.counts_per_line or self.counts_per_line < 1:
            raise ConfigError(f"counts_per_line={self.counts_per_line!r}: must be a positive integer")
        if self.counter_bits is not None and self.counter_bits not in COUNTER_BITS:
            raise ConfigError(f"counter_bits={self.counter_bits!r}: must be an integer from 8 to 64")

    @property
    def is_counts(self) -> bool:
        return self.lines is not None

    @property
    def counts_per_rev(self) -> float | None:
        return None if self.lines is None else float(self.lines * self.counts_per_line)


@dataclass(frozen=True)
class ReadOptions:
    """How to read a recording (all optional; the defaults read the canonical columns).

    Parameters
    ----------
    time_col, input_col, output_col, torque_col : str or None
        Column names. ``input_col``/``output_col`` default to ``input_deg``/``output_deg``, or to
        ``input_counts``/``output_counts`` when the encoder is given in counts. ``time_col=None``
        (with ``sample_rate_hz``) builds time from the row number. ``torque_col=None`` uses
        ``torque_Nm`` if the file has it; a torque column named explicitly must exist.
    input_encoder, output_encoder : Encoder
        Degrees (default) or counts.
    sample_rate_hz : float or None
        Sample rate [Hz], only used when the file has no time column.
    file_format : str
        ``auto`` (from the name, checked against the content), ``csv`` or ``parquet``.
    chunk_rows : int
        Rows per chunk [-].
    invert_output : bool
        The output encoder counts the other way round: negate its angle.
    gap_factor : float
        A time step longer than this many nominal sample periods is a gap [-].
    max_bad_fraction : float
        Largest fraction of dropped rows (missing values, duplicates) accepted [-].
    """

    time_col: str | None = "time_s"
    input_col: str | None = None
    output_col: str | None = None
    torque_col: str | None = None
    input_encoder: Encoder = field(default_factory=Encoder)
    output_encoder: Encoder = field(default_factory=Encoder)
    sample_rate_hz: float | None = None
    file_format: str = "auto"
    chunk_rows: int = DEFAULT_CHUNK_ROWS
    invert_output: bool = False
    gap_factor: float = GAP_FACTOR
    max_bad_fraction: float = MAX_BAD_FRACTION

    def __post_init__(self):
        if self.file_format not in FORMATS:
            raise ConfigError(f"format={self.file_format!r}: choose one of {', '.join(FORMATS)}")
        if isinstance(self.chunk_rows, bool) or int(self.chunk_rows) != self.chunk_rows or self.chunk_rows < 1:
            raise ConfigError(f"chunk_rows={self.chunk_rows!r}: must be a positive integer")
        if not (math.isfinite(self.gap_factor) and self.gap_factor > 1.0):
            raise ConfigError(f"gap_factor={self.gap_factor!r}: must be a number above 1")
        if not (0.0 <= self.max_bad_fraction < 1.0):
            raise ConfigError(f"max_bad_fraction={self.max_bad_fraction!r}: must lie in [0, 1)")
        roles = {"time_col": self.time_col, "input_col": self.input_col, "output_col": self.output_col,
                 "torque_col": self.torque_col}
        for role, name in roles.items():
            if name is not None and (not isinstance(name, str) or not name.strip()):
                raise ConfigError(f"{role}={name!r}: must name a column of the file (got an empty name)")
        named = {"time_col": self.time_col, "input_col": self.input_name, "output_col": self.output_name,
                 "torque_col": self.torque_col}
        seen = {}
        for role, name in named.items():
            if name is None:
                continue
            if name in seen:
                raise ConfigError(f"{role}={name!r}: the column is already the {seen[name].replace('_col', '')} column "
                                  f"({seen[name]}); each role needs its own column")
            seen[name] = role
        if self.time_col is None:
            if self.sample_rate_hz is None:
                raise ConfigError("time_col=None: without a time column give sample_rate_hz [Hz]")
        if self.sample_rate_hz is not None and not (math.isfinite(self.sample_rate_hz) and self.sample_rate_hz > 0):
            raise ConfigError(f"sample_rate_hz={self.sample_rate_hz!r}: must be a positive number [Hz]")

    @property
    def input_name(self) -> str:
        return self.input_col or ("input_counts" if self.input_encoder.is_counts else "input_deg")

    @property
    def output_name(self) -> str:
        return self.output_col or ("output_counts" if self.output_encoder.is_counts else "output_deg")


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


# --- file level -----------------------------------------------------------------------------------
def _closest(name, names):
    lower = {n.lower(): n for n in names}
    hit = difflib.get_close_matches(name.lower(), list(lower), n=1, cutoff=0.6)
    return f" (did you mean {lower[hit[0]]!r}?)" if hit else ""


def _sniff_format(path: Path, claimed: str) -> tuple[str, bool]:
    """Format and gzip flag of ``path``, checking the content against the name or option."""
    size = path.stat().st_size
    if size == 0:
        raise DataError(f"{path}: the file is empty, not a recording")
    with path.open("rb") as fh:
        head = fh.read(4096)
    is_parquet = head[:4] == _PARQUET_MAGIC
    is_gzip = head[:2] == _GZIP_MAGIC
    name = path.name.lower()
    if claimed == "auto":
        if name.endswith((".parquet", ".pq")):
            claimed = "parquet"
        elif name.endswith((".csv", ".csv.gz", ".txt", ".tsv")):
            claimed = "csv"
        else:
            return ("parquet" if is_parquet else "csv"), is_gzip
        source = "its name"
    else:
        source = f"format={claimed!r}"
    if claimed == "parquet" and not is_parquet:
        kind = "gzip-compressed data" if is_gzip else ("text" if b"\x00" not in head else "binary data")
        raise DataError(f"{path}: {source} says Parquet, but the file is {kind} (no 'PAR1' signature)")
    if claimed == "csv":
        if is_parquet:
            raise DataError(f"{path}: {source} says CSV, but the file is a Parquet file (starts with 'PAR1'); rename it or pass --format parquet")
        if not is_gzip and b"\x00" in head:
            raise DataError(f"{path}: {source} says CSV, but the file holds binary data (NUL bytes), not text")
        if name.endswith(".gz") and not is_gzip:
            raise DataError(f"{path}: the name says gzip, but the file is not gzip-compressed")
    return claimed, is_gzip


def _csv_header(path: Path, gz: bool) -> tuple[list[str], int, str]:
    """Column names, number of leading comment lines (``#``) and delimiter of a CSV file."""
    opener = gzip.open if gz else open
    skipped = 0
    try:
        with opener(path, "rt", newline="", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("#") or not line.strip():
                    skipped += 1
                    continue
                break
            else:
                raise DataError(f"{path}: the file holds no header line and no data")
    except UnicodeDecodeError:
        raise DataError(f"{path}: not a text CSV file (not UTF-8 text)") from None
    except (OSError, EOFError) as exc:
        raise DataError(f"{path}: cannot read as CSV ({exc})") from None
    counts = {d: line.count(d) for d in (",", ";", "\t")}
    delimiter = max(counts, key=counts.get)
    if counts[delimiter] == 0:
        delimiter = ","
    names = [n.strip() for n in next(csv.reader([line], delimiter=delimiter))]
    return names, skipped, delimiter


def _looks_numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


class _FileSource:
    """Raw numeric batches (dict name -> float64 array) of the needed columns of one file."""

    def __init__(self, path, wanted: list[str], optional: list[str], opts: ReadOptions):
        self.path = Path(path)
        if not self.path.exists():
            raise DataError(f"{self.path}: no such file")
        if not self.path.is_file():
            raise DataError(f"{self.path}: not a regular file")
        self.format, self.gz = _sniff_format(self.path, opts.file_format)
        self.opts = opts
        self.size_bytes = self.path.stat().st_size
        if self.format == "csv":
            try:
                self.names, self._skip, self._delim = _csv_header(self.path, self.gz)
            except (OSError, EOFError) as exc:  # a truncated or damaged .csv.gz
                raise DataError(f"{self.path}: cannot be read ({_reason(exc)}); a truncated or damaged file?") from None
            if all(_looks_numeric(n) for n in self.names if n):
                raise DataError(
                    f"{self.path}: the first line ({','.join(self.names[:4])}...) holds numbers, not column names; "
                    f"the file needs a header line naming its columns ({', '.join(wanted)})"
                )
            self.total_rows = None
        else:
            try:
                self._pf = pq.ParquetFile(self.path)
            except (pa.ArrowInvalid, OSError) as exc:
                raise DataError(f"{self.path}: not a readable Parquet file ({exc})") from None
            self.names = list(self._pf.schema_arrow.names)
            self.total_rows = self._pf.metadata.num_rows
        for name in wanted:
            if name not in self.names:
                hint = "map it with the column options (e.g. --input-col NAME)"
                for side in ("input", "output"):
                    if name == f"{side}_deg" and f"{side}_counts" in self.names:
                        hint = f"the file holds {side}_counts: give --{side}-lines (and --counts-per-line) to read encoder counts"
                raise DataError(
                    f"{self.path}: missing column {name!r}{_closest(name, self.names)}; columns present: "
                    f"{', '.join(self.names) or '(none)'}; {hint}"
                )
        self.columns = list(wanted) + [c for c in optional if c in self.names]
        if self.format == "parquet":
            schema = self._pf.schema_arrow
            for name in self.columns:
                typ = schema.field(name).type
                if not (pa.types.is_integer(typ) or pa.types.is_floating(typ) or pa.types.is_decimal(typ)):
                    raise DataError(f"{self.path}: column {name!r} holds {typ}, not numbers")
        self.bytes_done = 0

    def batches(self) -> Iterator[dict]:
        if self.format == "csv":
            yield from self._csv_batches()
        else:
            yield from self._parquet_batches()

    def _csv_batches(self):
        fh = open(self.path, "rb")  # read-only: the recording is never modified
        try:
            stream = pa.CompressedInputStream(pa.PythonFile(fh, mode="r"), "gzip") if self.gz else pa.PythonFile(fh, mode="r")
            read = pacsv.ReadOptions(skip_rows=self._skip, block_size=max(1 << 16, min(1 << 23, 40 * self.opts.chunk_rows)))
            parse = pacsv.ParseOptions(delimiter=self._delim)
            convert = pacsv.ConvertOptions(
                column_types={c: pa.float64() for c in self.columns},
                include_columns=self.columns,
                strings_can_be_null=False,
            )
            try:
                reader = pacsv.open_csv(stream, read_options=read, parse_options=parse, convert_options=convert)
                pending, n_pending = [], 0
                while True:
                    try:
                        batch = reader.read_next_batch()
                    except StopIteration:
                        break
                    self.bytes_done = fh.tell()
                    pending.append(batch)
                    n_pending += batch.num_rows
                    if n_pending >= self.opts.chunk_rows:
                        yield _to_numpy(pa.Table.from_batches(pending), self.columns)
                        pending, n_pending = [], 0
                if pending:
                    yield _to_numpy(pa.Table.from_batches(pending), self.columns)
            except pa.ArrowInvalid as exc:
                raise DataError(self._csv_error(exc)) from None
            except (OSError, EOFError) as exc:  # a truncated gzip stream, a read error half-way
                raise DataError(f"{self.path}: cannot be read to the end ({_reason(exc)}); a truncated or damaged "
                                f"file? rows read so far are not used") from None
        finally:
            fh.close()
        self.bytes_done = self.size_bytes

    def _csv_error(self, exc) -> str:
        text = str(exc)
        m = re.search(r"CSV column #(\d+)", text)
        col = f"column {self.names[int(m.group(1))]!r}" if m and int(m.group(1)) < len(self.names) else "a column"
        v = re.search(r"invalid value '([^']*)'", text)
        if v:
            return f"{self.path}: {col} holds {v.group(1)!r}, which is not a number"
        if "Expected" in text and "columns" in text:
            return f"{self.path}: a row has the wrong number of fields ({text.splitlines()[0]})"
        return f"{self.path}: not a readable CSV recording ({text.splitlines()[0]})"

    def _parquet_batches(self):
        try:
            for batch in self._pf.iter_batches(batch_size=self.opts.chunk_rows, columns=self.columns):
                self.bytes_done += batch.num_rows
                yield _to_numpy(batch, self.columns)
        except (pa.ArrowInvalid, OSError) as exc:
            raise DataError(f"{self.path}: corrupt Parquet data ({exc})") from None


def _reason(exc) -> str:
    """The system's or the decoder's reason, without any of the file's content."""
    text = getattr(exc, "strerror", None) or (str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    return text[:120]


def _to_numpy(table, columns) -> dict:
    out = {}
    for name in columns:
        col = table.column(name)
        if isinstance(col, pa.ChunkedArray):
            col = col.combine_chunks()
        if col.type != pa.float64():
            col = pc.cast(col, pa.float64())
        out[name] = col.to_numpy(zero_copy_only=False)
    return out


class _ArraySource:
    """Raw batches from in-memory arrays (the Python API and tests go through the same checks)."""

    format = "arrays"
    gz = False
    total_rows = None
    size_bytes = 0

    def __init__(self, arrays: dict, opts: ReadOptions):
        self.path = Path("<arrays>")
        self.names = list(arrays)
        self.opts = opts
        n = {len(np.asarray(v)) for v in arrays.values()}
        if len(n) != 1:
            raise DataError(f"arrays: the columns differ in length ({sorted(n)})")
        self._arrays = {k: np.asarray(v, dtype=float) for k, v in arrays.items()}
        self.total_rows = n.pop()
        self.columns = list(arrays)
        self.bytes_done = 0

    def batches(self):
        step = self.opts.chunk_rows
        for start in range(0, self.total_rows, step):
            self.bytes_done = min(start + step, self.total_rows)
            yield {k: v[start:start + step] for k, v in self._arrays.items()}


# --- cleaning and unwrapping -------------------------------------------------------------------------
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


class Recording:
    """A rig recording opened for chunked reading.

    Use :func:`open_recording` (file) or :meth:`from_arrays` (in memory). Iterating
    :meth:`chunks` reads the data once, cleans and unwraps it and fills :attr:`report`.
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
        needed = _needed_columns(opts)
        for name in needed:
            if name not in arrays:
                raise DataError(f"arrays: missing column {name!r}{_closest(name, list(arrays))}; columns given: {', '.join(arrays) or '(none)'}")
        if opts.torque_col and opts.torque_col not in arrays:
            raise DataError(f"arrays: missing torque column {opts.torque_col!r}")
        return cls(_ArraySource(arrays, opts), opts)

    @property
    def total_rows(self):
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
        opts, r, path = self.opts, self.report, self.path
        a_in = raw[self.input_col]
        a_out = raw[self.output_col]
        n = len(a_in)
        rows = row0 + np.arange(n)
        r.rows_read += n
        if self.time_col is None:
            t = (rows - 1) / opts.sample_rate_hz
        else:
            t = raw[self.time_col]
        torque = raw.get(self.torque_col) if self.torque_col else None
        ok = np.isfinite(t) & np.isfinite(a_in) & np.isfinite(a_out)
        if not ok.all():
            k = np.flatnonzero(~ok)
            if r.first_nan_row is None:
                r.first_nan_row = int(rows[k[0]])
            r.nan_rows += k.size
            t, a_in, a_out, rows = t[ok], a_in[ok], a_out[ok], rows[ok]
            torque = torque[ok] if torque is not None else None
        for side, col, arr, enc in (("input", self.input_col, a_in, opts.input_encoder), ("output", self.output_col, a_out, opts.output_encoder)):
            if enc.is_counts and arr.size and not np.all(arr == np.round(arr)):
                k = np.flatnonzero(arr != np.round(arr))[0]
                raise DataError(
                    f"{path}: {col} = {arr[k]:.9g} at data row {rows[k]} is not a whole number of counts; "
                    f"encoder counts must be integers (drop --{side}-lines if the column is in degrees)"
                )
        if t.size == 0:
            return None
        tt = np.concatenate(([self._t_last], t)) if self._t_last is not None else t
        dt_all = np.diff(tt)
        off = 1 if self._t_last is not None else 0  # dt_all[k - off] is the step into sample k
        back = np.flatnonzero(dt_all < 0)
        if back.size:
            k = back[0] + (1 - off)
            prev = tt[back[0]]
            raise DataError(
                f"{path}: time runs backwards at data row {rows[k]} ({self.time_col or 'time'} = {t[k]:.9g} s after "
                f"{prev:.9g} s); a recording must be in time order (sort it, or split it where the clock restarted)"
            )
        dup = np.flatnonzero(dt_all == 0)
        if dup.size:
            k = dup + (1 - off)  # indices into t of the later rows of each repeated timestamp
            prev_in = np.concatenate(([self._in.last_raw], a_in)) if off else a_in
            prev_out = np.concatenate(([self._out.last_raw], a_out)) if off else a_out
            conflict = (a_in[k] != prev_in[dup]) | (a_out[k] != prev_out[dup])
            if r.first_duplicate_row is None:
                r.first_duplicate_row = int(rows[k[0]])
            r.duplicate_rows += k.size
            r.conflicting_duplicates += int(np.count_nonzero(conflict))
            keep = np.ones(t.size, bool)
            keep[k] = False
            t, a_in, a_out, rows = t[keep], a_in[keep], a_out[keep], rows[keep]
            torque = torque[keep] if torque is not None else None
            if t.size == 0:
                return None
            tt = np.concatenate(([self._t_last], t)) if self._t_last is not None else t
            dt_all = np.diff(tt)
        first = self._t_last is None
        if first:
            if t.size < 2:
                return None  # a lone usable row before the next chunk: nothing to estimate from
            self._init_estimates(t, a_in, a_out, dt_all, rows)
        dt = dt_all
        d_in = self._in.steps(a_in, dt, rows, r, path)
        d_out = self._out.steps(a_out, dt, rows, r, path)
        rows_steps = rows[1:] if first else rows
        far = np.flatnonzero(~(np.abs(d_in) <= MAX_STEP_TURNS * 360.0))  # also NaN: a step no speed can bridge
        if far.size:
            k = far[0]
            t_prev = tt[k] if tt.size > k else float("nan")
            raise DataError(
                f"{path}: {opts.time_col or 'time'} jumps by {dt[k]:.6g} s at data row {rows_steps[k]} (to {t_prev + dt[k]:.6g} s): "
                f"across it the input would turn more than {MAX_STEP_TURNS:.0e} times; a corrupt timestamp? "
                f"(remove the row, or split the recording there)"
            )
        back = np.flatnonzero(d_in * self.input_direction < 0)
        if back.size:
            k = back[0]
            hint = ""
            if not opts.input_encoder.is_counts and np.nanmax(np.abs(a_in)) <= 2 * math.pi + 1e-6 and abs(abs(d_in[k]) - 2 * math.pi) < 0.05:
                hint = f" ({self.input_col} stays within [0, 2 pi) and falls by 2 pi: the angles look like radians; the rig needs degrees)"
            raise DataError(
                f"{path}: the input angle runs backwards at data row {rows_steps[k]} ({self.input_col} falls by "
                f"{abs(d_in[k]) * 3600.0:.4g} arcsec); the analysis needs the input turning steadily one way{hint}"
            )
        if first:
            c_in = self._in.first_value(a_in[0]) + np.concatenate(([0.0], np.cumsum(d_in)))
            c_out = self._out.first_value(a_out[0]) + np.concatenate(([0.0], np.cumsum(d_out)))
            step_dt = np.concatenate(([0.0], dt))
        else:
            c_in = self._in.last_cum + np.cumsum(d_in)
            c_out = self._out.last_cum + np.cumsum(d_out)
            step_dt = dt
        gap = step_dt > opts.gap_factor * self.dt_nominal  # gap[k]: the step into sample k is a gap
        if gap.any():
            k = np.flatnonzero(gap)
            r.gaps += k.size
            r.longest_gap_s = max(r.longest_gap_s, float(step_dt[k].max()))
            if r.first_gap_time_s is None:
                r.first_gap_time_s = float(t[k[0]] - step_dt[k[0]])
        # running speed estimates for the next chunk (over this chunk, from its carried start)
        t_start = t[0] if first else self._t_last
        span = t[-1] - t_start
        if span > 0:
            in_start = c_in[0] if first else self._in.last_cum
            out_start = c_out[0] if first else self._out.last_cum
            self._in.speed = (c_in[-1] - in_start) / span
            self._out.speed = (c_out[-1] - out_start) / span
        self._t_last = t[-1]
        self._in.last_raw, self._out.last_raw = a_in[-1], a_out[-1]
        self._in.last_cum, self._out.last_cum = c_in[-1], c_out[-1]
        r.rows_used += t.size
        return Chunk(t, c_in, c_out, torque, gap, int(row0))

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


def _needed_columns(opts: ReadOptions) -> list[str]:
    cols = [opts.time_col] if opts.time_col else []
    return cols + [opts.input_name, opts.output_name]


def open_recording(path, options: ReadOptions | None = None) -> Recording:
    """Open a rig recording (CSV, CSV.gz or Parquet) for chunked reading.

    Parameters
    ----------
    path : str or Path
        The file; it is opened read-only.
    options : ReadOptions, optional
        Column mapping, encoder description, format and repair thresholds.

    Returns
    -------
    Recording
        Iterate :meth:`Recording.chunks` to read it; :attr:`Recording.report` says what was repaired.

    Raises
    ------
    DataError
        The file is missing, empty, of another format than claimed, or lacks a needed column.
    """
    opts = options or ReadOptions()
    wanted = _needed_columns(opts)
    optional = ["torque_Nm"]
    if opts.torque_col:
        wanted.append(opts.torque_col)
        optional = []
    source = _FileSource(path, wanted, optional, opts)
    return Recording(source, opts)


def read_recording(path_or_recording, options: ReadOptions | None = None) -> dict:
    """Read a whole recording into memory (for small files and tests).

    Returns
    -------
    dict
        ``time_s``, ``input_deg``, ``output_deg`` (cumulative [deg]), ``torque_Nm`` (or None),
        ``gap_before`` and ``report`` (:class:`RepairReport`).
    """
    rec = path_or_recording if isinstance(path_or_recording, Recording) else open_recording(path_or_recording, options)
    parts = list(rec.chunks())
    cat = lambda name: np.concatenate([getattr(c, name) for c in parts])  # noqa: E731
    torque = cat("torque_Nm") if parts and parts[0].torque_Nm is not None else None
    return {
        "time_s": cat("time_s"),
        "input_deg": cat("input_deg"),
        "output_deg": cat("output_deg"),
        "torque_Nm": torque,
        "gap_before": cat("gap_before"),
        "report": rec.report,
    }
