"""Reading datasheet test recordings: the hysteresis (torque–angle) test and the bidirectional TE test.

:mod:`swingdrive.rig.io` reads the steady-rotation recordings of ``rig analyze``; it insists that the
input turns steadily one way, which is exactly what these two tests do not do (in the hysteresis test
one shaft is locked and the other twisted back and forth; in the bidirectional test the input reverses).
This module reads the same files with the same column mapping (:class:`~swingdrive.rig.io.ReadOptions`:
``--time-col``, ``--output-col``, ``--torque-col``, ``--output-lines``, ``--invert-output`` ...), the same
format checks and the same chunked reader (Parquet row groups, streaming CSV), and applies the checks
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
from swingdrive.rig.io import ReadOptions, _closest, _FileSource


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
    encoders = {"input": opts.input_encoder, "output": opts.output_encoder}
    wanted = ([opts.time_col] if opts.time_col else []) + [names[a] for a in angles]
    tq_name = opts.torque_col or "torque_Nm"
    try:
        if isinstance(path, dict):
            source = _DictSource(path, opts)
            label = "<arrays>"
        else:
            source = _FileSource(path, wanted, [tq_name], opts)
            label = str(source.path)
        for name in wanted:
            if name not in source.columns:
                raise TestDataError(f"{label}: missing column {name!r}{_closest(name, source.names)}; columns present: "
                                    f"{', '.join(source.names) or '(none)'}")
        if torque and tq_name not in source.columns:
            raise TestDataError(
                f"{label}: no torque column {tq_name!r}{_closest(tq_name, source.names)}; columns present: "
                f"{', '.join(source.names) or '(none)'}; the {what} needs the torque [N m] (map it with --torque-col NAME)"
            )
        parts = {k: [] for k in ["t", "tq"] + list(angles)}
        r = {"read": 0, "nan": 0, "first_nan": None, "dup": 0, "first_dup": None, "wraps": {a: 0 for a in angles}}
        last = {"t": None, **{a: None for a in angles}}
        cum = {a: None for a in angles}
        row0 = 1
        for raw in source.batches():
            n = len(raw[names[angles[0]]])
            rows = row0 + np.arange(n)
            row0 += n
            r["read"] += n
            t = raw[opts.time_col] if opts.time_col else (rows - 1) / opts.sample_rate_hz
            cols = {a: raw[names[a]] for a in angles}
            tq = raw.get(tq_name) if torque or tq_name in raw else None
            ok = np.isfinite(t)
            for a in angles:
                ok &= np.isfinite(cols[a])
            if tq is not None:
                ok &= np.isfinite(tq)
            if not ok.all():
                k = np.flatnonzero(~ok)
                r["first_nan"] = r["first_nan"] or int(rows[k[0]])
                r["nan"] += k.size
                t, rows = t[ok], rows[ok]
                cols = {a: v[ok] for a, v in cols.items()}
                tq = tq[ok] if tq is not None else None
            if t.size == 0:
                continue
            tt = np.concatenate(([last["t"]], t)) if last["t"] is not None else t
            dt = np.diff(tt)
            off = 1 if last["t"] is not None else 0
            back = np.flatnonzero(dt < 0)
            if back.size:
                k = back[0] + 1 - off
                raise TestDataError(
                    f"{label}: time runs backwards at data row {rows[k]} ({opts.time_col or 'time'} = {t[k]:.9g} s after "
                    f"{tt[back[0]]:.9g} s); a recording must be in time order (sort it, or split it where the clock restarted)"
                )
            dup = np.flatnonzero(dt == 0) + 1 - off
            if dup.size:
                r["first_dup"] = r["first_dup"] or int(rows[dup[0]])
                r["dup"] += dup.size
                keep = np.ones(t.size, bool)
                keep[dup] = False
                t, rows = t[keep], rows[keep]
                cols = {a: v[keep] for a, v in cols.items()}
                tq = tq[keep] if tq is not None else None
                if t.size == 0:
                    continue
            for a in angles:
                enc = encoders[a]
                v = cols[a]
                if enc.is_counts:
                    if not np.all(v == np.round(v)):
                        k = int(np.flatnonzero(v != np.round(v))[0])
                        raise TestDataError(f"{label}: {names[a]} = {v[k]:.9g} at data row {rows[k]} is not a whole number of "
                                            f"counts; encoder counts must be integers (drop --{a}-lines if the column is in degrees)")
                    prev = np.concatenate(([last[a]], v)) if last[a] is not None else v
                    d = np.diff(prev)
                    if enc.counter_bits is not None:
                        m = 2.0**enc.counter_bits
                        d = d - m * np.round(d / m)
                    d = d * (360.0 / enc.counts_per_rev)
                    first_deg = v[0] * 360.0 / enc.counts_per_rev
                else:
                    prev = np.concatenate(([last[a]], v)) if last[a] is not None else v
                    d = np.diff(prev)
                    first_deg = v[0]
                du = _unwrap_deg(d)
                r["wraps"][a] += int(np.count_nonzero(np.abs(du - d) > 1e-9))
                if opts.invert_output and a == "output":
                    du = -du
                    first_deg = -first_deg
                if cum[a] is None:
                    c = first_deg + np.concatenate(([0.0], np.cumsum(du)))
                else:
                    c = cum[a] + np.cumsum(du)
                cum[a] = float(c[-1])
                last[a] = float(v[-1])
                parts[a].append(c)
            last["t"] = float(t[-1])
            parts["t"].append(np.asarray(t, float))
            if tq is not None:
                parts["tq"].append(np.asarray(tq, float))
    except TestDataError:
        raise
    except DataError as exc:
        raise as_test_error(exc) from None
    used = sum(p.size for p in parts["t"])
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
    for a in angles:
        if r["wraps"][a]:
            repairs.append(f"{a} angle unwrapped at {r['wraps'][a]} step(s) across 360 deg (or a counter overflow)")
    out = {
        "time_s": np.concatenate(parts["t"]),
        "torque_Nm": np.concatenate(parts["tq"]) if parts["tq"] else None,
        "rows_read": r["read"],
        "rows_used": used,
        "dropped": bad,
        "repairs": repairs,
        "source": label,
        "format": getattr(source, "format", "arrays"),
    }
    for a in angles:
        out[f"{a}_deg"] = np.concatenate(parts[a])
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
