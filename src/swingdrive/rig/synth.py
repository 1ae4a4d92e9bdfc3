"""A virtual test rig: realistic encoder recordings of a drive whose TE is known.

It stands in for the rig of Wei 2020, sect. 6 (1600 r/min input, 20 N m, HEIDENHAIN grating
encoders of +-2" on the input and +-10" on the output), so that the whole measurement chain
(reading, unwrapping, resampling, averaging, comparison, identification) can be tested against a
known truth. Given the transmission error as a function of the wave generator angle, it produces
what the acquisition card would have recorded:

* **motion**: the input turns at ``speed_rpm`` with a sinusoidal speed ripple
  ``omega (1 + ripple sin(2 pi f t))``; the ring follows ``eta = phi / (s i) + d s TE(phi)``
  (MODEL.md sect. 2, ``d`` the sense of the input, ``s`` that of the ring);
* **encoder accuracy**: each encoder adds a slowly varying error that is periodic in its own shaft
  angle (the grating's eccentricity and division error: harmonics 1 to ``harmonics`` with seeded
  random amplitudes and phases), scaled so that its extreme value is exactly the rated accuracy;
* **noise**: white, Gaussian, ``noise_arcsec`` RMS (interpolation noise of the electronics);
* **quantisation**: the reading is floored to whole counts of ``lines * counts_per_line`` per rev;
* **format**: degrees wrapped to [0, 360) (absolute encoders, default) or cumulative, or raw counts
  with an optional counter width so that the counter overflows as real hardware does.

Every random draw comes from ``numpy.random.Generator`` streams spawned from ``seed`` (one per
encoder noise, the torque and the encoder errors), each drawn in sample order, so a recording does
not depend on the chunk size used to make it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from swingdrive.constants import DEG_PER_ARCSEC
from swingdrive.exceptions import ConfigError
from swingdrive.validation import is_real

DEFAULT_CHUNK_ROWS = 1 << 20  # rows generated at a time: memory stays flat for 1e7-row files
MAX_ROWS = 10**9  # rows of one recording: ~60 GB of CSV and ~25 min to write; a larger count is a typo
INPUT_ACCURACY_ARCSEC = 2.0  # Wei 2020, sect. 6: input angle sensor +-2"
OUTPUT_ACCURACY_ARCSEC = 10.0  # Wei 2020, sect. 6: output angle sensor +-10"
DEFAULT_LINES = 18000  # a typical grating of that class (e.g. 18 000 lines per revolution)
DEFAULT_COUNTS_PER_LINE = 100  # interpolation x 25, quadrature x 4: 0.72" per count, finer than the
# rated accuracies, as on a real precision rig


@dataclass(frozen=True)
class EncoderModel:
    """An angle encoder of the virtual rig.

    Parameters
    ----------
    lines : int
        Grating lines per revolution [1/rev].
    counts_per_line : int
        Counts per line after interpolation and quadrature [-].
    accuracy_arcsec : float
        Rated accuracy: the systematic error stays within +- this value [arcsec].
    noise_arcsec : float
        RMS of the random reading noise [arcsec].
    harmonics : int
        Number of harmonics of the systematic error (per shaft revolution) [-].
    """

    lines: int = DEFAULT_LINES
    counts_per_line: int = DEFAULT_COUNTS_PER_LINE
    accuracy_arcsec: float = INPUT_ACCURACY_ARCSEC
    noise_arcsec: float = 0.1
    harmonics: int = 3

    def __post_init__(self):
        for name in ("lines", "counts_per_line", "harmonics"):
            v = getattr(self, name)
            if not is_real(v) or not float(v).is_integer() or v < (0 if name == "harmonics" else 1):
                raise ConfigError(f"{name}={v!r}: must be a positive integer")
        for name in ("accuracy_arcsec", "noise_arcsec"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ConfigError(f"{name}={v!r}: must be a finite number >= 0 [arcsec]")

    @property
    def counts_per_rev(self) -> int:
        """Counts per revolution of the encoder: lines times counts per line."""
        return int(self.lines * self.counts_per_line)


@dataclass(frozen=True)
class VirtualRig:
    """Operating conditions and instruments of the virtual rig (defaults: Wei 2020, sect. 6).

    Parameters
    ----------
    speed_rpm : float
        Mean input speed [r/min]; negative turns the input clockwise.
    ripple_fraction : float
        Semi-amplitude of the speed ripple as a fraction of the mean speed [-].
    ripple_hz : float or None
        Frequency of the ripple [Hz]; None: once per input revolution.
    sample_rate_hz : float
        Sampling rate of the acquisition [Hz].
    duration_s : float
        Length of the recording [s].
    input_encoder, output_encoder : EncoderModel
        The two encoders (+-2" and +-10" by default).
    torque_Nm : float or None
        Mean load torque written to the ``torque_Nm`` column [N m]; None: no torque column.
    torque_noise_Nm : float
        RMS of the torque reading noise [N m].
    input_start_deg : float
        Wave generator angle at t = 0 [deg].
    input_zero_deg : float
        WG angle at which the input encoder reads zero [deg] (a mounting offset of the encoder).
    output_zero_deg : float
        Ring angle at which the output encoder reads zero [deg].
    angles : str
        ``wrapped`` (degrees in [0, 360)), ``cumulative`` (degrees) or ``counts``.
    counter_bits : int or None
        With ``angles="counts"``: width of the (unsigned) hardware counter [bit]; None: 64-bit.
    seed : int
        Seed of every random draw.
    """

    speed_rpm: float = 1600.0
    ripple_fraction: float = 0.002
    ripple_hz: float | None = None
    sample_rate_hz: float = 20000.0
    duration_s: float = 2.0
    input_encoder: EncoderModel = field(default_factory=EncoderModel)
    output_encoder: EncoderModel = field(default_factory=lambda: EncoderModel(accuracy_arcsec=OUTPUT_ACCURACY_ARCSEC, noise_arcsec=0.5))
    torque_Nm: float | None = 20.0
    torque_noise_Nm: float = 0.2
    input_start_deg: float = 0.0
    input_zero_deg: float = 0.0
    output_zero_deg: float = 0.0
    angles: str = "wrapped"
    counter_bits: int | None = None
    seed: int = 0

    def __post_init__(self):
        def finite(name, positive=False):
            v = getattr(self, name)
            if not is_real(v) or not math.isfinite(v) or (positive and v <= 0):
                rule = "a positive finite number" if positive else "a finite number"
                raise ConfigError(f"{name}={v!r}: must be {rule}")

        finite("speed_rpm")
        if self.speed_rpm == 0:
            raise ConfigError("speed_rpm=0: the rig must turn")
        finite("sample_rate_hz", True)
        finite("duration_s", True)
        finite("ripple_fraction")
        if not 0 <= self.ripple_fraction < 1:
            raise ConfigError(f"ripple_fraction={self.ripple_fraction!r}: must lie in [0, 1)")
        if self.ripple_hz is not None:
            finite("ripple_hz", True)
        finite("torque_noise_Nm")
        finite("input_start_deg")
        finite("input_zero_deg")
        finite("output_zero_deg")
        if self.angles not in ("wrapped", "cumulative", "counts"):
            raise ConfigError(f"angles={self.angles!r}: choose wrapped, cumulative or counts")
        if self.counter_bits is not None and not (isinstance(self.counter_bits, int) and 8 <= self.counter_bits <= 64):
            raise ConfigError(f"counter_bits={self.counter_bits!r}: must be an integer from 8 to 64")
        if self.torque_Nm is not None:
            finite("torque_Nm")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ConfigError(f"seed={self.seed!r}: must be an integer >= 0")
        if self.rows < 2:
            raise ConfigError(f"duration_s={self.duration_s:g} s at {self.sample_rate_hz:g} Hz gives fewer than 2 samples")
        if self.rows > MAX_ROWS:
            raise ConfigError(f"duration_s={self.duration_s:g} s at {self.sample_rate_hz:g} Hz gives {self.rows:.3g} samples; "
                              f"a recording holds at most {MAX_ROWS:.0e} (shorten duration_s or lower sample_rate_hz)")

    @property
    def rows(self) -> int:
        """Samples in the recording: duration [s] times sample rate [Hz], rounded down."""
        return int(math.floor(self.duration_s * self.sample_rate_hz))


def encoder_error(accuracy_arcsec: float, harmonics: int, rng: np.random.Generator) -> Callable:
    """Systematic error of an encoder: a function ``error(shaft angle [deg]) -> [deg]``.

    Harmonic ``h`` gets an amplitude ``c_h / h`` (``c_h`` uniform in [0.5, 1]) and a uniform random
    phase; the sum is scaled so that its extreme over a revolution is exactly ``accuracy_arcsec``.
    Returns a function of the shaft angle so that every chunk uses the same error.
    """
    if harmonics == 0 or accuracy_arcsec == 0:
        return lambda deg: np.zeros_like(np.asarray(deg, float))
    h = np.arange(1, harmonics + 1)
    amp = rng.uniform(0.5, 1.0, harmonics) / h
    ph = rng.uniform(0.0, 2.0 * np.pi, harmonics)
    grid = np.radians(np.arange(0.0, 360.0, 0.05))
    peak = np.max(np.abs(np.sin(np.outer(grid, h) + ph) @ amp))
    scale = accuracy_arcsec * DEG_PER_ARCSEC / peak

    def err(deg):
        x = np.radians(np.asarray(deg, float))
        out = np.zeros_like(x)
        for k in range(harmonics):
            out += amp[k] * np.sin(h[k] * x + ph[k])
        return out * scale

    return err


def order_te(orders, signed_ratio: float) -> Callable:
    """A TE made of known orders: ``TE = sum A cos(order theta + phase)``, ``theta = phi / (s i)``.

    Parameters
    ----------
    orders : iterable of (order, amplitude_deg, phase_deg)
        Orders per output revolution [-], amplitudes [deg], phases [deg].
    signed_ratio : float
        ``s i`` [-].

    Returns
    -------
    callable
        ``te(wg_angle [rad]) -> TE [rad]``, the form :func:`simulate` takes.
    """
    terms = [(float(o), math.radians(a), math.radians(p)) for o, a, p in orders]

    def te(wg_angle):
        theta = np.asarray(wg_angle, float) / signed_ratio
        out = np.zeros_like(theta)
        for o, a, p in terms:
            out += a * np.cos(o * theta + p)
        return out

    return te


def periodic_te(wg_angle, te, period=None) -> Callable:
    """A TE known at sample points, as a periodic function (linear interpolation).

    Parameters
    ----------
    wg_angle : array_like
        Increasing WG angles [rad] covering one period.
    te : array_like
        TE there [rad].
    period : float, optional
        Period in WG angle [rad]; default: the span plus one step.
    """
    x = np.asarray(wg_angle, float)
    y = np.asarray(te, float)
    if period is None:
        period = x[-1] - x[0] + (x[1] - x[0])
    x0 = x[0]
    xp = np.concatenate((x - x0, [period]))
    yp = np.concatenate((y, [y[0]]))

    def f(phi):
        return np.interp(np.mod(np.asarray(phi, float) - x0, period), xp, yp)

    return f


def simulate(te_function: Callable, signed_ratio: float, rig: VirtualRig = VirtualRig(), chunk_rows: int = DEFAULT_CHUNK_ROWS) -> Iterator[pa.Table]:
    """Generate a recording chunk by chunk.

    Parameters
    ----------
    te_function : callable
        ``TE(wg_angle [rad]) -> [rad]``, positive = output ahead (e.g. from :func:`order_te`, or a
        model curve through :func:`periodic_te`).
    signed_ratio : float
        ``s i`` of the drive [-] (``Design.signed_ratio``).
    rig : VirtualRig
        Conditions and instruments.
    chunk_rows : int
        Rows per generated table [-].

    Yields
    ------
    pyarrow.Table
        Columns ``time_s``, ``input_deg``/``output_deg`` (or ``input_counts``/``output_counts``),
        and ``torque_Nm`` when ``rig.torque_Nm`` is set.
    """
    # one generator per random stream, so that the draws do not depend on the chunk size
    rng_enc, rng_in, rng_out, rng_tq = (np.random.default_rng(s) for s in np.random.SeedSequence(rig.seed).spawn(4))
    e_in = encoder_error(rig.input_encoder.accuracy_arcsec, rig.input_encoder.harmonics, rng_enc)
    e_out = encoder_error(rig.output_encoder.accuracy_arcsec, rig.output_encoder.harmonics, rng_enc)
    omega = rig.speed_rpm * 6.0  # [deg/s]
    d = 1.0 if omega > 0 else -1.0
    s = 1.0 if signed_ratio > 0 else -1.0
    f_rip = rig.ripple_hz if rig.ripple_hz is not None else abs(rig.speed_rpm) / 60.0
    w_rip = 2.0 * math.pi * f_rip
    cpr_in, cpr_out = rig.input_encoder.counts_per_rev, rig.output_encoder.counts_per_rev
    n_total = rig.rows
    for n0 in range(0, n_total, chunk_rows):
        n = np.arange(n0, min(n_total, n0 + chunk_rows))
        t = n / rig.sample_rate_hz
        phi = rig.input_start_deg + omega * t
        if rig.ripple_fraction:
            phi -= omega * rig.ripple_fraction / w_rip * (np.cos(w_rip * t) - 1.0)
        te = np.degrees(te_function(np.radians(phi)))
        eta = phi / signed_ratio + d * s * te
        noise_in = rng_in.standard_normal(n.size) * (rig.input_encoder.noise_arcsec * DEG_PER_ARCSEC)
        noise_out = rng_out.standard_normal(n.size) * (rig.output_encoder.noise_arcsec * DEG_PER_ARCSEC)
        shaft_in = phi - rig.input_zero_deg
        read_in = shaft_in + e_in(shaft_in) + noise_in
        shaft_out = eta - rig.output_zero_deg
        read_out = shaft_out + e_out(shaft_out) + noise_out
        c_in = np.floor(read_in * (cpr_in / 360.0))
        c_out = np.floor(read_out * (cpr_out / 360.0))
        cols = {"time_s": t}
        if rig.angles == "counts":
            if rig.counter_bits is not None:
                m = float(2**rig.counter_bits)
                c_in, c_out = np.mod(c_in, m), np.mod(c_out, m)
            cols["input_counts"] = c_in.astype(np.int64) if rig.counter_bits is None or rig.counter_bits < 64 else c_in.astype(np.uint64)
            cols["output_counts"] = c_out.astype(np.int64) if rig.counter_bits is None or rig.counter_bits < 64 else c_out.astype(np.uint64)
        else:
            a_in = c_in * (360.0 / cpr_in)
            a_out = c_out * (360.0 / cpr_out)
            if rig.angles == "wrapped":
                a_in, a_out = np.mod(a_in, 360.0), np.mod(a_out, 360.0)
            cols["input_deg"], cols["output_deg"] = a_in, a_out
        if rig.torque_Nm is not None:
            cols["torque_Nm"] = rig.torque_Nm + rng_tq.standard_normal(n.size) * rig.torque_noise_Nm
        yield pa.table(cols)


def simulate_arrays(te_function: Callable, signed_ratio: float, rig: VirtualRig = VirtualRig()) -> dict:
    """The whole recording as a dict of numpy arrays (for tests and small examples)."""
    table = pa.concat_tables(list(simulate(te_function, signed_ratio, rig)))
    return {name: table.column(name).to_numpy() for name in table.column_names}


def write_recording(path, tables, file_format: str = "auto") -> Path:
    """Write generated tables to ``path`` (CSV, CSV.gz or Parquet, from the name or ``file_format``).

    Returns
    -------
    Path
        The file written.
    """
    path = Path(path)
    fmt = file_format
    name = path.name.lower()
    if fmt == "auto":
        if name.endswith((".parquet", ".pq")):
            fmt = "parquet"
        elif name.endswith((".csv", ".csv.gz")):
            fmt = "csv"
        else:
            raise ConfigError(f"out={str(path)!r}: cannot tell the format from the name; use .csv, .csv.gz or .parquet (or --format)")
    if fmt not in ("csv", "parquet"):
        raise ConfigError(f"format={fmt!r}: choose csv or parquet")
    writer = None
    sink = None
    try:
        for table in tables:
            if writer is None:
                if fmt == "parquet":
                    writer = pq.ParquetWriter(path, table.schema, compression="snappy")
                else:
                    sink = pa.CompressedOutputStream(str(path), "gzip") if name.endswith(".gz") else pa.OSFile(str(path), "wb")
                    writer = pacsv.CSVWriter(sink, table.schema)
            writer.write_table(table)
    finally:
        if writer is not None:
            writer.close()
        if sink is not None:
            sink.close()
    return path
