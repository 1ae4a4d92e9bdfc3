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

The reading is two layers: :mod:`swingdrive.rig.sources` (file formats, columns, encoders, raw
batches) and :mod:`swingdrive.rig.cleaning` (the checks, repairs and unwrapping above, into
:class:`~swingdrive.rig.cleaning.Recording` chunks). This module opens a file through both;
:class:`~swingdrive.rig.sources.Encoder` and :class:`~swingdrive.rig.sources.ReadOptions`, the options
of :func:`open_recording`, can be imported from here too.
"""

from __future__ import annotations

import numpy as np

from swingdrive.rig.cleaning import Recording
from swingdrive.rig.sources import Encoder, FileSource, ReadOptions, needed_columns

__all__ = ["Encoder", "ReadOptions", "open_recording", "read_recording"]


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
    wanted = needed_columns(opts)
    optional = ["torque_Nm"]
    if opts.torque_col:
        wanted.append(opts.torque_col)
        optional = []
    source = FileSource(path, wanted, optional, opts)
    return Recording(source, opts)


def read_recording(path_or_recording, options: ReadOptions | None = None) -> dict:
    """Read a whole recording into memory (for small files and tests).

    Returns
    -------
    dict
        ``time_s``, ``input_deg``, ``output_deg`` (cumulative [deg]), ``torque_Nm`` (or None),
        ``gap_before`` and ``report`` (:class:`~swingdrive.rig.cleaning.RepairReport`).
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
