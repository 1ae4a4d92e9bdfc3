"""Reading datasheet test recordings: the hysteresis (torque–angle) test and the bidirectional TE test.

:mod:`swingdrive.rig.io` (through :mod:`swingdrive.rig.cleaning`) reads the steady-rotation recordings
of ``rig analyze``; it insists that the input turns steadily one way, which is exactly what these two
tests do not do (in the hysteresis test one shaft is locked and the other twisted back and forth; in the
bidirectional test the input reverses). This module reads the same files with the same column mapping
(:class:`~swingdrive.rig.sources.ReadOptions`: ``--time-col``, ``--output-col``, ``--torque-col``,
``--output-lines``, ``--invert-output`` ...), the same format checks and the same chunked reader
(:class:`~swingdrive.rig.sources.FileSource`: Parquet row groups, streaming CSV), and applies the checks
that fit a test that moves both ways:

=====================================  ==============================================================
problem                                what happens
=====================================  ==============================================================
row with a missing/NaN value           row dropped, counted (error above ``max_bad_fraction``)
duplicate timestamp                    later row dropped, counted
time running backwards                 error naming the row: a recording must be in time order
angle wrapped at 360 deg               unwrapped by the nearest-step rule (steps must stay < 180 deg)
counter overflow (counts)              unwrapped modulo ``2**counter_bits`` when the width is given
missing column (torque for the         error listing the columns present
hysteresis test)
=====================================  ==============================================================

What comes out is a dict of whole float64 columns (24 bytes per row for three columns: a 1e7-row test
needs about 240 MB; the reading itself stays chunked). The file is only ever opened for reading.

Errors are :class:`TestDataError`, a :class:`~swingdrive.exceptions.DataError` whose exit code is 2 (the
project's rule for bad input; ``rig analyze`` keeps its documented 3).
"""

from __future__ import annotations

import numpy as np

from swingdrive.exceptions import DataError
from swingdrive.rig.sources import FileSource, ReadOptions, closest_hint


class TestDataError(DataError):
    """An unusable test recording (exit code 2)."""

    __test__ = False  # not a pytest test class
    exit_code = 2


def as_test_error(exc: DataError) -> TestDataError:
    """The same message as a :class:`TestDataError` (exit code 2)."""
    return exc if isinstance(exc, TestDataError) else TestDataError(str(exc))


def _unwrap_deg(d: np.ndarray) -> np.ndarray:
    """Steps [deg] brought to the nearest of ``d + 360 k`` (``|step| < 180 deg``)."""
    return d - 360.0 * np.round(d / 360.0)


def read_test_recording(path, options: ReadOptions | None = None, *, angles=("output",), torque: bool = True,
                        what: str = "test") -> dict:
    """Read a test recording into whole columns.

    Parameters
    ----------
    path : str or Path, or dict
        The file (CSV, CSV.gz, Parquet), or a dict of in-memory arrays with the mapped column names.
    options : ReadOptions, optional
        Column mapping and encoders (as for ``rig analyze``).
    angles : tuple of str
        Which angle columns to read: ``"input"`` and/or ``"output"``.
    torque : bool
        The torque column is required.
    what : str
        The test's name, for messages.

    Returns
    -------
    dict
        ``time_s`` [s], ``input_deg`` / ``output_deg`` (cumulative [deg], as requested), ``torque_Nm``
        [N m] (or None), ``rows_read``, ``rows_used``, ``dropped`` (rows), ``repairs`` (sentences),
        ``source``, ``format``.

    Raises
    ------
    TestDataError
        Missing column, time running backwards, too many unusable rows, fewer than 2 rows.
    """
    opts = options or ReadOptions()
    names = {"input": opts.input_name, "output": opts.output_name}
    wanted = ([opts.time_col] if opts.time_col else []) + [names[a] for a in angles]
    tq_name = opts.torque_col or "torque_Nm"
    try:
        if isinstance(path, dict):
            source = _DictSource(path, opts)
            label = "<arrays>"
        else:
            source = FileSource(path, wanted, [tq_name], opts)
            label = str(source.path)
        _check_columns(source, label, wanted, tq_name if torque else None, what)
        columns = _TestColumns(opts, angles, label, tq_name, torque)
        for raw in source.batches():
            columns.feed(raw)
    except TestDataError:
        raise
    except DataError as exc:
        raise as_test_error(exc) from None
    return columns.result(getattr(source, "format", "arrays"))


def _check_columns(source, label: str, wanted, tq_name: str | None, what: str) -> None:
    """Every wanted column, and the torque column ``tq_name`` unless None, must be present."""
    for name in wanted:
        if name not in source.columns:
            raise TestDataError(f"{label}: missing column {name!r}{closest_hint(name, source.names)}; columns present: "
                                f"{', '.join(source.names) or '(none)'}")
    if tq_name is not None and tq_name not in source.columns:
        raise TestDataError(
            f"{label}: no torque column {tq_name!r}{closest_hint(tq_name, source.names)}; columns present: "
            f"{', '.join(source.names) or '(none)'}; the {what} needs the torque [N m] (map it with --torque-col NAME)"
        )


def _keep(mask, rows, t, cols: dict, tq):
    """The rows where ``mask`` is true, of every column."""
    return rows[mask], t[mask], {a: v[mask] for a, v in cols.items()}, (tq[mask] if tq is not None else None)


class _TestColumns:
    """Whole columns of a test recording, gathered batch by batch: rows with a missing value and repeated
    timestamps dropped (counted), time order checked, each angle unwrapped into a cumulative angle [deg]."""

    def __init__(self, opts: ReadOptions, angles, label: str, tq_name: str, torque: bool):
        self.opts, self.angles, self.label = opts, tuple(angles), label
        self.tq_name, self.torque = tq_name, torque
        self.names = {"input": opts.input_name, "output": opts.output_name}
        self.encoders = {"input": opts.input_encoder, "output": opts.output_encoder}
        self.parts = {k: [] for k in ["t", "tq"] + list(angles)}
        self.r = {"read": 0, "nan": 0, "first_nan": None, "dup": 0, "first_dup": None, "wraps": {a: 0 for a in angles}}
        self.last = {"t": None, **{a: None for a in angles}}  # last time [s] and raw angle readings
        self.cum = {a: None for a in angles}  # last cumulative angles [deg]
        self.row0 = 1

    def feed(self, raw: dict) -> None:
        """Add one raw batch (dict column name -> array)."""
        opts, r = self.opts, self.r
        n = len(raw[self.names[self.angles[0]]])
        rows = self.row0 + np.arange(n)
        self.row0 += n
        r["read"] += n
        t = raw[opts.time_col] if opts.time_col else (rows - 1) / opts.sample_rate_hz
        cols = {a: raw[self.names[a]] for a in self.angles}
        tq = raw.get(self.tq_name) if self.torque or self.tq_name in raw else None
        rows, t, cols, tq = self._drop_missing(rows, t, cols, tq)
        if t.size == 0:
            return
        kept = self._drop_duplicates(rows, t, cols, tq)
        if kept is None:
            return
        rows, t, cols, tq = kept
        for a in self.angles:
            self.parts[a].append(self._unwrap(a, cols[a], rows))
        self.last["t"] = float(t[-1])
        self.parts["t"].append(np.asarray(t, float))
        if tq is not None:
            self.parts["tq"].append(np.asarray(tq, float))

    def _drop_missing(self, rows, t, cols, tq):
        """Drop the rows with a missing or non-finite value (the torque too, when it is read)."""
        ok = np.isfinite(t)
        for a in self.angles:
            ok &= np.isfinite(cols[a])
        if tq is not None:
            ok &= np.isfinite(tq)
        if ok.all():
            return rows, t, cols, tq
        k = np.flatnonzero(~ok)
        self.r["first_nan"] = self.r["first_nan"] or int(rows[k[0]])
        self.r["nan"] += k.size
        return _keep(ok, rows, t, cols, tq)

    def _drop_duplicates(self, rows, t, cols, tq):
        """Refuse time running backwards; drop the later rows of repeated timestamps (None: none left)."""
        last_t = self.last["t"]
        tt = np.concatenate(([last_t], t)) if last_t is not None else t
        dt = np.diff(tt)
        off = 1 if last_t is not None else 0
        back = np.flatnonzero(dt < 0)
        if back.size:
            k = back[0] + 1 - off
            raise TestDataError(
                f"{self.label}: time runs backwards at data row {rows[k]} ({self.opts.time_col or 'time'} = {t[k]:.9g} s after "
                f"{tt[back[0]]:.9g} s); a recording must be in time order (sort it, or split it where the clock restarted)"
            )
        dup = np.flatnonzero(dt == 0) + 1 - off
        if not dup.size:
            return rows, t, cols, tq
        self.r["first_dup"] = self.r["first_dup"] or int(rows[dup[0]])
        self.r["dup"] += dup.size
        keep = np.ones(t.size, bool)
        keep[dup] = False
        rows, t, cols, tq = _keep(keep, rows, t, cols, tq)
        return None if t.size == 0 else (rows, t, cols, tq)

    def _unwrap(self, a: str, v, rows) -> np.ndarray:
        """Cumulative angle [deg] of the batch's readings ``v`` of angle ``a`` (degrees or counts)."""
        enc = self.encoders[a]
        if enc.is_counts:
            if not np.all(v == np.round(v)):
                k = int(np.flatnonzero(v != np.round(v))[0])
                raise TestDataError(f"{self.label}: {self.names[a]} = {v[k]:.9g} at data row {rows[k]} is not a whole number of "
                                    f"counts; encoder counts must be integers (drop --{a}-lines if the column is in degrees)")
            prev = np.concatenate(([self.last[a]], v)) if self.last[a] is not None else v
            d = np.diff(prev)
            if enc.counter_bits is not None:
                m = 2.0**enc.counter_bits
                d = d - m * np.round(d / m)
            d = d * (360.0 / enc.counts_per_rev)
            first_deg = v[0] * 360.0 / enc.counts_per_rev
        else:
            prev = np.concatenate(([self.last[a]], v)) if self.last[a] is not None else v
            d = np.diff(prev)
            first_deg = v[0]
        du = _unwrap_deg(d)
        self.r["wraps"][a] += int(np.count_nonzero(np.abs(du - d) > 1e-9))
        if self.opts.invert_output and a == "output":
            du = -du
            first_deg = -first_deg
        if self.cum[a] is None:
            c = first_deg + np.concatenate(([0.0], np.cumsum(du)))
        else:
            c = self.cum[a] + np.cumsum(du)
        self.cum[a] = float(c[-1])
        self.last[a] = float(v[-1])
        return c

    def result(self, fmt: str) -> dict:
        """The whole columns and what was repaired (see :func:`read_test_recording`); too few rows is an error."""
        r, label, opts = self.r, self.label, self.opts
        used = sum(p.size for p in self.parts["t"])
        if r["read"] == 0:
            raise TestDataError(f"{label}: the recording holds no data rows")
        if used < 2:
            raise TestDataError(f"{label}: only {used} usable row(s) of {r['read']}; a recording needs at least 2")
        bad = r["nan"] + r["dup"]
        if bad > opts.max_bad_fraction * r["read"]:
            raise TestDataError(
                f"{label}: {bad} of {r['read']} rows ({100.0 * bad / r['read']:.3g} %) are unusable (missing values or repeated "
                f"timestamps), more than max_bad_fraction={opts.max_bad_fraction:g}"
            )
        repairs = []
        if r["nan"]:
            repairs.append(f"dropped {r['nan']} row(s) with a missing or non-finite value (first at data row {r['first_nan']})")
        if r["dup"]:
            repairs.append(f"dropped {r['dup']} row(s) repeating the previous timestamp (first at data row {r['first_dup']})")
        for a in self.angles:
            if r["wraps"][a]:
                repairs.append(f"{a} angle unwrapped at {r['wraps'][a]} step(s) across 360 deg (or a counter overflow)")
        out = {
            "time_s": np.concatenate(self.parts["t"]),
            "torque_Nm": np.concatenate(self.parts["tq"]) if self.parts["tq"] else None,
            "rows_read": r["read"],
            "rows_used": used,
            "dropped": bad,
            "repairs": repairs,
            "source": label,
            "format": fmt,
        }
        for a in self.angles:
            out[f"{a}_deg"] = np.concatenate(self.parts[a])
        return out


class _DictSource:
    """In-memory columns, batched like a file (tests and the Python API go through the same checks)."""

    format = "arrays"

    def __init__(self, arrays: dict, opts: ReadOptions):
        self.names = list(arrays)
        self.columns = list(arrays)
        lengths = {len(np.asarray(v)) for v in arrays.values()}
        if len(lengths) != 1:
            raise TestDataError(f"<arrays>: the columns differ in length ({sorted(lengths)})")
        self._arrays = {k: np.asarray(v, dtype=float) for k, v in arrays.items()}
        self._n = lengths.pop()
        self._step = opts.chunk_rows

    def batches(self):
        for s in range(0, self._n, self._step):
            yield {k: v[s:s + self._step] for k, v in self._arrays.items()}
