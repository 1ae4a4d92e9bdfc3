"""Synthetic torque–angle (hysteresis) test recordings with known figures.

A hysteresis test locks one shaft and twists the other through ``+-T_peak`` a few times while the
output angle and the torque are recorded (GB/T 35089, GB/T 40731). This module makes such recordings
from a known curve so that :mod:`swingdrive.rig.hysteresis` can be checked against closed forms, and so
that the loaded-drive model can be put through a virtual rig:

* **torque schedule**: from zero up to ``+T_peak`` (the virgin loading, which the analysis discards), then
  ``cycles`` times down to ``-T_peak`` and back up, with a dwell at every turning point, and back to zero;
  the torque ramps at a constant rate (torque-controlled test);
* **friction** (Coulomb, torque ``T_f``, e.g. seals and bearings between the loaded and the measured
  point) as the play operator of width ``2 T_f`` on the torque: the drive sees ``x = T - T_f`` while the
  torque rises, ``x = T + T_f`` while it falls, and sticks (``x`` constant) for the first ``2 T_f`` after
  each reversal. This is what opens the loop beyond the backlash;
* **the drive's curve** ``theta = curve(x)`` [arcmin]: any callable; :func:`piecewise_curve` gives the
  datasheet idealisation (stiffness ``K1``, ``K2``, ``K3`` over ``0..T1``, ``T1..T2``, ``T2..``, and a
  backlash ``b``: a jump of ``b`` at ``x = 0``);
* **instruments**: torque-sensor noise (white, Gaussian) [N m], angle-encoder noise [arcsec] and an
  encoder quantisation (counts per revolution), each from its own seeded stream.

For the piecewise-linear curve and ``T_f + 0.03 T_R <= T1`` the figures of MODEL.md sect. 9 are:
lost motion ``0.06 T_R / K1 + b``; hysteresis loss ``2 T_f / K1 + b`` (friction below ``T1``);
the mid-line is ``theta_e(T) + b/2`` away from the tips, and at the tip the descending branch sticks at
``curve(T_peak - T_f)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from swingdrive.exceptions import ConfigError


def piecewise_curve(stiffness_Nm_per_arcmin, thresholds_Nm=(), backlash_arcmin: float = 0.0) -> Callable:
    """An odd, piecewise-linear torque–angle curve with a backlash.

    Parameters
    ----------
    stiffness_Nm_per_arcmin : sequence of float
        ``K1, K2, ...``: the slope of each torque range [N m/arcmin]; one more than thresholds.
    thresholds_Nm : sequence of float
        ``T1 < T2 < ...``: where the slope changes [N m].
    backlash_arcmin : float
        Free play [arcmin]: the angle jumps by this at zero torque.

    Returns
    -------
    callable
        ``curve(x [N m]) -> angle [arcmin]``, ``sign(x) (g(|x|) + b / 2)``.
    """
    k = np.asarray(stiffness_Nm_per_arcmin, float)
    th = np.asarray(thresholds_Nm, float)
    if k.size != th.size + 1 or np.any(k <= 0) or np.any(np.diff(th) <= 0) or np.any(th <= 0):
        raise ConfigError("piecewise_curve: need positive stiffnesses, one more than the increasing positive thresholds")
    edges = np.concatenate(([0.0], th))
    base = np.concatenate(([0.0], np.cumsum(np.diff(edges) / k[:-1])))  # angle at each edge [arcmin]

    def curve(x):
        x = np.asarray(x, float)
        a = np.abs(x)
        j = np.searchsorted(edges, a, side="right") - 1
        return np.sign(x) * (base[j] + (a - edges[j]) / k[j] + 0.5 * backlash_arcmin)

    return curve


@dataclass(frozen=True)
class LoopTest:
    """Conditions and instruments of a (virtual) hysteresis test.

    Parameters
    ----------
    peak_torque_Nm : float
        Turning-point torque ``T_peak`` [N m] (normally the rated torque).
    cycles : int
        Full loops ``+T_peak -> -T_peak -> +T_peak`` after the virgin loading [-].
    ramp_s : float
        Time of one ramp from ``-T_peak`` to ``+T_peak`` [s].
    dwell_s : float
        Hold at each turning point [s].
    sample_rate_hz : float
        [Hz].
    friction_Nm : float
        Coulomb friction torque ``T_f`` [N m].
    torque_noise_Nm : float
        RMS of the torque reading [N m].
    angle_noise_arcsec : float
        RMS of the angle reading [arcsec].
    counts_per_rev : int or None
        Encoder resolution: the angle is floored to whole counts [1/rev]; None: not quantised.
    angle_offset_deg : float
        The encoder's reading at zero twist [deg] (an absolute encoder's mounting offset).
    seed : int
        Seed of the random streams.
    """

    peak_torque_Nm: float = 100.0
    cycles: int = 3
    ramp_s: float = 20.0
    dwell_s: float = 1.0
    sample_rate_hz: float = 500.0
    friction_Nm: float = 0.0
    torque_noise_Nm: float = 0.0
    angle_noise_arcsec: float = 0.0
    counts_per_rev: int | None = None
    angle_offset_deg: float = 0.0
    seed: int = 0

    def __post_init__(self):
        for name in ("peak_torque_Nm", "ramp_s", "sample_rate_hz"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{name}={v!r}: must be a positive number")
        for name in ("dwell_s", "friction_Nm", "torque_noise_Nm", "angle_noise_arcsec"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"{name}={v!r}: must be a number >= 0")
        if isinstance(self.cycles, bool) or int(self.cycles) != self.cycles or self.cycles < 1:
            raise ConfigError(f"cycles={self.cycles!r}: must be a positive integer")
        if self.friction_Nm >= self.peak_torque_Nm:
            raise ConfigError(f"friction_Nm={self.friction_Nm!r}: must stay below the peak torque")


def torque_schedule(test: LoopTest, rows: int | None = None):
    """The true torque against time and the ramp direction (+1 rising, -1 falling, 0 dwell).

    Returns
    -------
    t : ndarray [s], torque : ndarray [N m], direction : ndarray [-]
    """
    P, r, d = test.peak_torque_Nm, test.ramp_s, test.dwell_s
    knots_t, knots_T = [0.0, r / 2.0], [0.0, P]  # virgin loading
    for _ in range(test.cycles):
        for target in (-P, P):
            if d > 0:
                knots_t.append(knots_t[-1] + d)
                knots_T.append(knots_T[-1])
            knots_t.append(knots_t[-1] + r)
            knots_T.append(target)
    if d > 0:
        knots_t.append(knots_t[-1] + d)
        knots_T.append(knots_T[-1])
    knots_t.append(knots_t[-1] + r / 2.0)
    knots_T.append(0.0)
    n = rows if rows is not None else int(math.floor(knots_t[-1] * test.sample_rate_hz)) + 1
    t = np.arange(n) / test.sample_rate_hz
    T = np.interp(t, knots_t, knots_T)
    slope = np.sign(np.diff(knots_T))
    seg = np.clip(np.searchsorted(knots_t, t, side="right") - 1, 0, slope.size - 1)
    return t, T, slope[seg]


def play_operator(torque, friction_Nm: float) -> np.ndarray:
    """The torque the drive sees behind a Coulomb friction ``T_f``: the play operator of half-width ``T_f``.

    ``x_k = min(T_k + T_f, max(T_k - T_f, x_{k-1}))`` with ``x_0 = T_0 - T_f sign(T_0)``, evaluated
    exactly and vectorised: on each monotone run the result is a running max (rising) or min (falling).
    """
    T = np.asarray(torque, float)
    if friction_Nm == 0:
        return T.copy()
    x = np.empty_like(T)
    d = np.sign(np.diff(T))
    # split into monotone runs (zero steps join the current run)
    d_filled = d.copy()
    nz = np.flatnonzero(d_filled)
    if nz.size == 0:
        return T - friction_Nm * np.sign(T[0])
    idx = np.maximum.accumulate(np.where(d_filled != 0, np.arange(d.size), 0))
    d_filled = d_filled[idx]
    d_filled[: nz[0]] = d_filled[nz[0]]
    run_start = np.concatenate(([0], np.flatnonzero(np.diff(d_filled)) + 1))
    run_end = np.concatenate((run_start[1:], [d.size])) + 1  # sample index after the run's last step
    x_prev = T[0] - friction_Nm * np.sign(T[0])
    for a, b in zip(run_start, run_end):
        seg = T[a:b]
        if d_filled[a] > 0:
            xs = np.maximum(np.maximum.accumulate(seg - friction_Nm), x_prev)
        else:
            xs = np.minimum(np.minimum.accumulate(seg + friction_Nm), x_prev)
        xs = np.clip(xs, seg - friction_Nm, seg + friction_Nm)
        x[a:b] = xs
        x_prev = xs[-1]
    return x


def simulate_loop(curve: Callable, test: LoopTest = LoopTest(), *, output_col: str = "output_deg") -> dict:
    """A hysteresis test recording of a drive whose torque–angle curve is ``curve``.

    Parameters
    ----------
    curve : callable
        ``curve(torque [N m]) -> twist angle [arcmin]``, increasing (e.g. :func:`piecewise_curve`).
    test : LoopTest
        Schedule, friction, instruments and seed.
    output_col : str
        Name of the angle column.

    Returns
    -------
    dict
        Columns ``time_s`` [s], ``output_deg`` [deg] (or ``output_col``), ``torque_Nm`` [N m], and the
        noise-free ``true_torque_Nm`` and ``true_angle_arcmin`` (not written to files).
    """
    t, T, _ = torque_schedule(test)
    x = play_operator(T, test.friction_Nm)
    theta = np.asarray(curve(x), float)  # [arcmin]
    rng_t, rng_a = (np.random.default_rng(s) for s in np.random.SeedSequence(test.seed).spawn(2))
    reading = test.angle_offset_deg + theta / 60.0 + rng_a.standard_normal(t.size) * (test.angle_noise_arcsec / 3600.0)
    if test.counts_per_rev:
        reading = np.floor(reading * (test.counts_per_rev / 360.0)) * (360.0 / test.counts_per_rev)
    torque_read = T + rng_t.standard_normal(t.size) * test.torque_noise_Nm
    return {"time_s": t, output_col: reading, "torque_Nm": torque_read, "true_torque_Nm": T, "true_angle_arcmin": theta}


def write_loop(path, rec: dict, file_format: str = "auto"):
    """Write the recorded columns of :func:`simulate_loop` (CSV, CSV.gz or Parquet)."""
    import pyarrow as pa

    from swingdrive.rig.synth import write_recording

    cols = {k: v for k, v in rec.items() if not k.startswith("true_")}
    return write_recording(path, [pa.table(cols)], file_format)


@dataclass(frozen=True)
class BidirectionalTest:
    """Conditions and instruments of a (virtual) bidirectional TE test.

    Parameters
    ----------
    revolutions : float
        Output revolutions of each run [-] (at least 1).
    runs : int
        Forward + backward pairs [-].
    output_rpm : float
        Output speed [r/min] (the input turns ``i`` times faster).
    dwell_s : float
        Hold at each reversal [s].
    sample_rate_hz : float
        [Hz].
    input_noise_arcsec, output_noise_arcsec : float
        RMS reading noise of each encoder [arcsec].
    input_counts_per_rev, output_counts_per_rev : int or None
        Encoder resolution (floored to whole counts); None: not quantised.
    seed : int
    """

    revolutions: float = 1.1
    runs: int = 2
    output_rpm: float = 10.0
    dwell_s: float = 0.2
    sample_rate_hz: float = 2000.0
    input_noise_arcsec: float = 0.0
    output_noise_arcsec: float = 0.0
    input_counts_per_rev: int | None = None
    output_counts_per_rev: int | None = None
    seed: int = 0


def simulate_bidirectional(forward, backward, signed_ratio: float, test: BidirectionalTest = BidirectionalTest()) -> dict:
    """A bidirectional TE test recording.

    Parameters
    ----------
    forward, backward : callable
        ``deviation(input angle [deg]) -> [arcsec]`` of the output, in its own sense, while the input
        turns forward (angle growing) and backward: ``s eta = phi / i + deviation``.
    signed_ratio : float
        ``s i`` [-].
    test : BidirectionalTest

    Returns
    -------
    dict
        ``time_s``, ``input_deg``, ``output_deg`` (cumulative [deg]).
    """
    i = abs(signed_ratio)
    s = 1.0 if signed_ratio > 0 else -1.0
    span = 360.0 * i * test.revolutions  # input angle of a run [deg]
    w = 6.0 * test.output_rpm * i  # input speed [deg/s]
    knots_t, knots_p = [0.0], [0.0]
    for _ in range(test.runs):
        for target in (span, 0.0):
            knots_t.append(knots_t[-1] + span / w)
            knots_p.append(target)
            knots_t.append(knots_t[-1] + test.dwell_s)
            knots_p.append(target)
    t = np.arange(int(knots_t[-1] * test.sample_rate_hz) + 1) / test.sample_rate_hz
    phi = np.interp(t, knots_t, knots_p)
    seg = np.clip(np.searchsorted(knots_t, t, side="right") - 1, 0, len(knots_t) - 2)
    slope = np.sign(np.diff(knots_p))[seg]
    # direction of the last motion (a dwell keeps the direction it ended)
    last = np.where(slope != 0, np.arange(slope.size), 0)
    np.maximum.accumulate(last, out=last)
    moving = slope[last]
    moving[moving == 0] = 1.0
    dev = np.where(moving > 0, forward(phi), backward(phi))  # [arcsec]
    eta = s * (phi / i + dev / 3600.0)
    rng_i, rng_o = (np.random.default_rng(q) for q in np.random.SeedSequence(test.seed).spawn(2))
    read_in = phi + rng_i.standard_normal(t.size) * test.input_noise_arcsec / 3600.0
    read_out = eta + rng_o.standard_normal(t.size) * test.output_noise_arcsec / 3600.0
    if test.input_counts_per_rev:
        read_in = np.floor(read_in * test.input_counts_per_rev / 360.0) * (360.0 / test.input_counts_per_rev)
    if test.output_counts_per_rev:
        read_out = np.floor(read_out * test.output_counts_per_rev / 360.0) * (360.0 / test.output_counts_per_rev)
    return {"time_s": t, "input_deg": read_in, "output_deg": read_out}
