"""Where a rig recording's raw numbers come from: file formats, columns, encoders, chunked batches.

A recording is a table with the columns ``time_s``, ``input_deg`` and ``output_deg`` (each angle
either wrapped to [0, 360) as an absolute encoder reports it, or cumulative) and an optional
``torque_Nm``; or, instead of degrees, raw encoder counts (``input_counts``, ``output_counts``) with the
counts per revolution given by ``lines x counts_per_line`` (:class:`Encoder`). Column names can be
mapped (:class:`ReadOptions`). Files are CSV (optionally gzip-compressed) or Parquet and are read in
chunks (``pyarrow.csv.open_csv`` streaming, ``pyarrow.parquet.ParquetFile.iter_batches``), so a
recording of tens of millions of rows never sits in memory. The input file is only ever opened for
reading.

This module owns the file level: the format is taken from the name and checked against the content
(a Parquet file named ``.csv``, text named ``.parquet``, an empty file, a truncated gzip stream are
refused), the header and delimiter of a CSV file are read, the needed columns are checked (the closest
name is suggested), and the columns come out as raw float64 batches (``dict`` name -> array) from a
file (:class:`FileSource`) or from in-memory arrays (:class:`ArraySource`). What is done with the
numbers (checks, repairs, unwrapping) is :mod:`swingdrive.rig.cleaning`.
"""

from __future__ import annotations

import csv
import difflib
import gzip
import math
import re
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
GAP_FACTOR = 4.0  # a time step longer than 4 nominal sample periods is a gap. Shorter holes (up to
# 3 lost samples) are bridged by the linear resampling, which then still holds the highest expected
# order of the paper's drive (order 120, ~37 samples per cycle at 20 kHz) to about 1.5 % locally.
MAX_BAD_FRACTION = 0.05  # more than 5 % unusable rows means the file is not a usable recording.
COUNTER_BITS = tuple(range(8, 65))  # counter widths accepted, and tried when detecting an overflow.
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
        """The column holds encoder counts, not degrees."""
        return self.lines is not None

    @property
    def counts_per_rev(self) -> float | None:
        """Counts per revolution [1/rev], ``lines * counts_per_line``; None for a column in degrees."""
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
        """The input angle column: ``input_col``, else ``input_deg`` (or ``input_counts`` for counts)."""
        return self.input_col or ("input_counts" if self.input_encoder.is_counts else "input_deg")

    @property
    def output_name(self) -> str:
        """The output angle column: ``output_col``, else ``output_deg`` (or ``output_counts`` for counts)."""
        return self.output_col or ("output_counts" if self.output_encoder.is_counts else "output_deg")


def closest_hint(name: str, names) -> str:
    """`` (did you mean 'x'?)`` naming the column of ``names`` closest to ``name`` (case-blind), or ``""``."""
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


class FileSource:
    """Raw numeric batches (dict name -> float64 array) of the needed columns of one file.

    Parameters
    ----------
    path : str or Path
        The recording; opened read-only.
    wanted : list of str
        Columns that must be present (an error names the closest column and lists those present).
    optional : list of str
        Columns read when present.
    opts : ReadOptions
        Format claimed and rows per chunk.

    Attributes
    ----------
    format : str
        ``csv`` or ``parquet``, checked against the content.
    names, columns : list of str
        The file's columns; those read.
    total_rows : int or None
        Rows of a Parquet file (None for CSV: unknown until read).
    size_bytes, bytes_done : int
        File size [B] and progress (bytes for CSV, rows for Parquet).
    """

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
                    f"{self.path}: missing column {name!r}{closest_hint(name, self.names)}; columns present: "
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
        """Raw batches of about ``chunk_rows`` rows each, in file order (a file is read once)."""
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
            reader = None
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
                if reader is not None:  # stop its read-ahead thread before the file goes: a thread left
                    reader.close()  # reading a closed file aborts the interpreter at exit ("terminate called")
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


class ArraySource:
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

    def batches(self) -> Iterator[dict]:
        """Slices of ``chunk_rows`` rows, in order."""
        step = self.opts.chunk_rows
        for start in range(0, self.total_rows, step):
            self.bytes_done = min(start + step, self.total_rows)
            yield {k: v[start:start + step] for k, v in self._arrays.items()}


def needed_columns(opts: ReadOptions) -> list[str]:
    """The columns every recording must have: time (unless built from the rate), input and output angle."""
    cols = [opts.time_col] if opts.time_col else []
    return cols + [opts.input_name, opts.output_name]
