"""The hysteresis (torque–angle) test: lost motion, hysteresis loss, torsional rigidity, K1–K3.

A reducer's datasheet figures of stiffness and play come from one test (GB/T 35089, GB/T 40731; the
same as the makers' catalogues): one shaft locked, the torque on the other ramped through ``+-T_R``
(``T_R`` the rated torque) one or more times, the output angle and the torque recorded. The curve
angle-against-torque is a loop: the *loading* branch (torque rising from ``-T_R`` to ``+T_R``) and the
*unloading* branch (falling back). Definitions (MODEL.md sect. 9), with ``theta_up(T)`` and
``theta_down(T)`` the two branches and ``m(T) = (theta_up + theta_down) / 2`` the loop's mid-line:

* **lost motion** ``= m(+3 % T_R) - m(-3 % T_R)`` [arcmin]: the angle between the loop's mid-points at
  +-3 % of the rated torque;
* **hysteresis loss** ``= theta_down(0) - theta_up(0)`` [arcmin]: the width of the loop at zero torque,
  each branch read on the side it comes from (the unloading branch coming from ``+T_R``, the loading one
  from ``-T_R``); it holds the backlash and what friction adds;
* **torsional rigidity** = the secant of the mid-line between 50 % and 100 % ``T_R`` [N m/arcmin];
* **K1, K2, K3** (thresholds ``T1 < T2 < T_R``) = the secants of the mid-line over ``0..T1``,
  ``T1..T2``, ``T2..T_R`` [N m/arcmin], ``m(0)`` being the centre of the loop at zero torque.

Each secant is read on both halves of the loop and the two slopes averaged (``K = (K+ + K-) / 2``, as
:func:`swingdrive.load.datasheet` states the predicted rigidity); the halves are reported too (a drive may
be stiffer one way).

How the branches are found, robustly:

* **Spikes**: a torque sample more than 5 % ``T_R`` (and 8 robust sigmas) off the smoothed torque is a
  glitch of the sensor or the acquisition; it is removed and counted.
* **Turning points**: a Schmitt trigger on the smoothed torque at ``+-25 % T_R`` splits the recording
  into positive and negative excursions; torque-sensor noise far below 25 % of the rated torque cannot
  flip it. The turning point of an excursion is the extreme of the torque smoothed over about 1 % of a ramp;
  a dwell at a turning point is a plateau, and wherever in it the extreme falls, the angle there is the
  same. The first loading from rest (the virgin curve) and a last partial ramp are not branches.
* **Reading a branch at a torque level ``tau``**: two windows of ``0.5 % T_R`` of smoothed torque next
  to ``tau``, on the side the branch comes from; the mean torque and mean angle of each window are two
  points on the branch (means of a locally straight branch sampled uniformly lie on it, whatever the
  noise), and the straight line through them is evaluated at ``tau``. Reading from the approach side
  keeps a branch's own reading off the jump through the backlash on the far side; windows of 0.5 %
  keep it inside a straight piece of the curve.
* **Cycles**: consecutive unloading + loading branches make a cycle; the figures use the readings
  averaged over all cycles, and the **repeatability** is the largest spread (max - min over cycles) of
  any branch reading.

If the torque never reaches ``T_R``, the top secant is read up to the smallest turning-point torque
reached (and said so); below 50 % of ``T_R`` on either side the test is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from swingdrive.exceptions import ConfigError
from swingdrive.rig.sources import ReadOptions
from swingdrive.rig.testio import TestDataError, read_test_recording

LOST_MOTION_FRACTION = 0.03  # GB/T 40731 and the makers' catalogues: mid-points at +-3 % T_R
RIGIDITY_FROM, RIGIDITY_TO = 0.5, 1.0  # torsional rigidity: secant between 50 % and 100 % T_R
SCHMITT_FRACTION = 0.25  # excursions switch at +-25 % T_R: far above any torque-sensor noise, below 50 %
MIN_REACH = 0.5  # a test that does not reach 50 % T_R both ways cannot give the rigidity
FULL_REACH = 0.98  # turning points within 2 % below T_R count as reaching it (the controller's overshoot
# and undershoot are of that order); below, the top of the secant is the torque reached, and a note says so
WINDOW_FRACTION = 0.005  # reading windows of 0.5 % T_R: inside a straight piece of the curve for a friction
# torque up to ~2 % T_R (the +-3 % reading then stays clear of the jump through the backlash)
SMOOTH_FRACTION = 0.005  # the torque is smoothed over 1/200 of an excursion (~1 % T_R of ramp) to find
# turning points and to select reading windows
SPIKE_FRACTION = 0.05  # a torque sample 5 % T_R (and 8 robust sigmas) off its smoothed value is a glitch
MIN_WINDOW_SAMPLES = 3  # fewer samples in a reading window: sample faster or ramp slower
PLOT_POINTS = 20000  # samples kept for the figure


@dataclass(frozen=True)
class Reading:
    """One branch read at one torque level."""

    cycle: int
    branch: str  # "up" (loading, torque rising) or "down" (unloading)
    torque_Nm: float
    angle_arcmin: float


@dataclass
class HysteresisResult:
    """Figures of a hysteresis test (all angles [arcmin], stiffnesses [N m/arcmin], torques [N m]).

    Angles are measured from the loop's centre at zero torque (the mean of the two branches there), so
    that the encoder's zero drops out; ``centre_deg`` is that centre in the encoder's reading.
    ``levels`` maps each torque level read to ``(theta_up, theta_down, mid)`` averaged over the cycles;
    ``loop_torque_Nm``/``loop_angle_arcmin`` are the used samples (decimated) for the figure.
    """

    source: str
    rated_torque_Nm: float
    lost_motion_arcmin: float
    hysteresis_loss_arcmin: float
    rigidity_Nm_per_arcmin: float
    rigidity_halves_Nm_per_arcmin: tuple
    rigidity_range_Nm: tuple
    thresholds_Nm: tuple | None
    k_Nm_per_arcmin: tuple | None
    repeatability_arcmin: float | None
    cycles_used: int
    per_cycle: list
    levels: dict
    peak_torque_Nm: tuple
    angle_sign: int
    centre_deg: float
    rows_read: int
    rows_used: int
    repairs: list
    notes: list = field(default_factory=list)
    loop_torque_Nm: np.ndarray = field(default=None, repr=False)
    loop_angle_arcmin: np.ndarray = field(default=None, repr=False)
    loop_cycle: np.ndarray = field(default=None, repr=False)

    def plot(self, path=None):
        """The torque [N·m]--angle [arcmin] loop and its zoom at zero torque; returns the Figure, written to
        ``path`` if given (:func:`swingdrive.rig.plot_tests.plot_hysteresis`)."""
        from swingdrive.rig.plot_tests import plot_hysteresis

        return plot_hysteresis(self, path)

    def to_dict(self) -> dict:
        """The figures [arcmin, N m/arcmin, N m], per cycle and per level, and the data report as JSON values."""
        k = self.k_Nm_per_arcmin
        return {
            "source": self.source,
            "rated_torque_Nm": self.rated_torque_Nm,
            "lost_motion_arcmin": self.lost_motion_arcmin,
            "hysteresis_loss_arcmin": self.hysteresis_loss_arcmin,
            "rigidity_Nm_per_arcmin": self.rigidity_Nm_per_arcmin,
            "rigidity_positive_Nm_per_arcmin": self.rigidity_halves_Nm_per_arcmin[0],
            "rigidity_negative_Nm_per_arcmin": self.rigidity_halves_Nm_per_arcmin[1],
            "rigidity_from_Nm": self.rigidity_range_Nm[0],
            "rigidity_to_Nm": self.rigidity_range_Nm[1],
            "thresholds_Nm": list(self.thresholds_Nm) if self.thresholds_Nm else None,
            "k1_Nm_per_arcmin": k[0] if k else None,
            "k2_Nm_per_arcmin": k[1] if k else None,
            "k3_Nm_per_arcmin": k[2] if k else None,
            "repeatability_arcmin": self.repeatability_arcmin,
            "cycles_used": self.cycles_used,
            "cycles": self.per_cycle,
            "levels": [{"torque_Nm": t, "up_arcmin": u, "down_arcmin": d, "mid_arcmin": m}
                       for t, (u, d, m) in sorted(self.levels.items())],
            "peak_torque_Nm": {"positive": self.peak_torque_Nm[0], "negative": self.peak_torque_Nm[1]},
            "angle_sign": self.angle_sign,
            "centre_deg": self.centre_deg,
            "data": {"rows_read": self.rows_read, "rows_used": self.rows_used, "repairs": list(self.repairs)},
            "notes": list(self.notes),
        }


def _moving_average(x: np.ndarray, k: int) -> np.ndarray:
    """Centred moving average over ``k`` (odd) samples, shorter at the ends."""
    n = x.size
    if k <= 1 or n < k:
        return x.astype(float, copy=True)
    h = k // 2
    c = np.concatenate(([0.0], np.cumsum(x)))
    out = np.empty(n)
    out[h:n - h] = (c[k:] - c[:-k]) / k
    i = np.arange(h)
    out[:h] = c[i + h + 1] / (i + h + 1)  # the first samples: from the start
    j = np.arange(n - h, n)
    out[n - h:] = (c[n] - c[j - h]) / (n - j + h)  # the last: to the end
    return out


def _schmitt(torque: np.ndarray, level: float) -> np.ndarray:
    """+1 / -1 state of a Schmitt trigger at ``+-level`` (0 before the first switch)."""
    mark = np.where(torque >= level, 1, np.where(torque <= -level, -1, 0)).astype(np.int8)
    idx = np.where(mark != 0, np.arange(mark.size), 0)
    np.maximum.accumulate(idx, out=idx)
    state = mark[idx]
    return state


def _excursions(state):
    change = np.flatnonzero(np.diff(state) != 0) + 1
    starts = np.concatenate(([0], change))
    ends = np.concatenate((change, [state.size]))
    return [(int(a), int(b), int(state[a])) for a, b in zip(starts, ends) if state[a] != 0]


def smoothing_width(torque: np.ndarray, rated_torque: float) -> int:
    """Samples (odd) over which the torque is smoothed: 1/200 of the median excursion beyond +-25 % T_R."""
    exc = _excursions(_schmitt(torque, SCHMITT_FRACTION * rated_torque))
    if not exc:
        return 1
    lengths = np.sort([b - a for a, b, _ in exc])
    # the length of the excursion a sample lies in, at the median sample: a spike's one-sample
    # excursions carry no weight
    typical = lengths[np.searchsorted(np.cumsum(lengths), 0.5 * lengths.sum())]
    return 2 * int(0.5 * SMOOTH_FRACTION * typical) + 1  # odd: centred, no lag


def find_turning_points(torque: np.ndarray, rated_torque: float, k: int | None = None):
    """Indices of the turning points and the smoothed torque.

    The Schmitt trigger runs on the smoothed torque, so that a lone spike of the sensor cannot flip it.

    Returns
    -------
    turns : ndarray of int
        Sample indices of the turning points, in time order, alternating maxima and minima.
    smooth : ndarray
        The smoothed torque [N m].
    """
    level = SCHMITT_FRACTION * rated_torque
    smooth = _moving_average(torque, smoothing_width(torque, rated_torque) if k is None else k)
    excursions = _excursions(_schmitt(smooth, level))
    turns = []
    for j, (a, b, s) in enumerate(excursions):
        seg = smooth[a:b] * s
        i = a + int(np.argmax(seg))
        peak = seg[i - a]
        last = j == len(excursions) - 1
        # a turning point needs the torque to retreat afterwards: into the next excursion, or by the
        # Schmitt level within the last one
        if last and not (peak - seg[i - a:].min() >= level):
            continue
        if i == 0:
            continue
        turns.append(i)
    return np.asarray(turns, int), smooth


def torque_spikes(torque: np.ndarray, rated_torque: float, k: int | None = None) -> np.ndarray:
    """Samples whose torque departs from its smoothed value by more than 8 robust sigmas and 5 % T_R.

    A centred moving average follows a ramp exactly and rounds a turning point by at most ~0.3 % T_R,
    so a departure beyond 5 % T_R is a glitch of the sensor or the acquisition, not the test.
    """
    k = smoothing_width(torque, rated_torque) if k is None else k
    smooth = _moving_average(torque, k)
    resid = torque - smooth
    mad = float(np.median(np.abs(resid - np.median(resid))))
    limit = max(8.0 * 1.4826 * mad, SPIKE_FRACTION * rated_torque)
    first = np.abs(resid) > limit
    if not first.any():
        return first
    # a spike also pulls its neighbours' average: smooth again with the spikes replaced, keep what is still off
    cleaned = np.where(first, smooth, torque)
    return np.abs(torque - _moving_average(cleaned, k)) > limit


def _read_branch(smooth, torque, angle, a, b, tau, rising, w):
    """Angle [arcmin] of the branch ``a..b`` at torque ``tau`` (see the module docstring), or None."""
    ts = smooth[a:b + 1]
    sides = (-1.0, 1.0) if rising else (1.0, -1.0)  # approach side first
    for side in sides:
        pts = []
        for j in (1, 2):
            lo, hi = sorted((tau + side * (j - 1) * w, tau + side * j * w))
            m = (ts >= lo) & (ts < hi)
            n = int(np.count_nonzero(m))
            if n < MIN_WINDOW_SAMPLES:
                break
            pts.append((float(torque[a:b + 1][m].mean()), float(angle[a:b + 1][m].mean())))
        if len(pts) == 2:
            (t1, y1), (t2, y2) = pts
            if t2 == t1:
                return y1
            return y1 + (y2 - y1) * (tau - t1) / (t2 - t1)
    return None


def analyze_hysteresis_data(data: dict, rated_torque_Nm: float, thresholds_Nm=None) -> HysteresisResult:
    """Figures of a hysteresis test from read columns (see :func:`analyze_hysteresis`).

    Parameters
    ----------
    data : dict
        From :func:`~swingdrive.rig.testio.read_test_recording`: ``torque_Nm`` [N m], ``output_deg``
        [deg], ``source`` and optionally ``rows_read``, ``rows_used``, ``repairs``.
    rated_torque_Nm : float
        ``T_R`` [N m].
    thresholds_Nm : (float, float), optional
        ``T1, T2`` [N m] for K1, K2, K3.

    Returns
    -------
    HysteresisResult
    """
    T_R = _check_rated(rated_torque_Nm)
    th = _check_thresholds(thresholds_Nm, T_R)
    src = data["source"]
    notes = []
    torque, angle, k_smooth = _despiked(np.asarray(data["torque_Nm"], float), np.asarray(data["output_deg"], float) * 60.0,
                                        T_R, src, notes)  # angle [arcmin]
    turns, smooth = find_turning_points(torque, T_R, k_smooth)
    cycles = _cycles(turns, smooth, src, notes)
    pos_peaks = [float(smooth[i]) for i in turns if smooth[i] > 0]
    neg_peaks = [float(-smooth[i]) for i in turns if smooth[i] < 0]
    top_pos = min(T_R, min(pos_peaks))
    top_neg = min(T_R, min(neg_peaks))
    for name, top in (("positive", top_pos), ("negative", top_neg)):
        if top < MIN_REACH * T_R:
            raise TestDataError(f"{src}: a {name} turning point reaches only {top:.4g} N m, below 50 % of the rated torque {T_R:g} N m")
        if top < FULL_REACH * T_R:
            notes.append(f"the {name} turning points reach {top:.4g} N m ({100 * top / T_R:.3g} % of T_R): the rigidity "
                         f"secant of that half ends there, not at T_R")
    # levels read: +-3 %, 0, +-50 %, +-top, +-thresholds
    levels = {0.0, LOST_MOTION_FRACTION * T_R, -LOST_MOTION_FRACTION * T_R, RIGIDITY_FROM * T_R, -RIGIDITY_FROM * T_R,
              top_pos, -top_neg}
    if th:
        levels |= {th[0], th[1], -th[0], -th[1]}
    levels = sorted(levels)
    lv = np.asarray(levels)
    reading = _read_cycles(cycles, smooth, torque, angle, levels, WINDOW_FRACTION * T_R, src)
    sign, centre, reading, mean, angle = _centred(reading, angle, lv, notes)
    mid = 0.5 * (mean[0] + mean[1])
    tops = (T_R, top_pos, top_neg)
    lm, hl, rig, halves = _figures(mean, lv, tops)
    per_cycle = []
    for c in range(len(cycles)):
        lm_c, hl_c, rig_c, _ = _figures(reading[c], lv, tops)
        per_cycle.append({"cycle": c + 1, "lost_motion_arcmin": lm_c, "hysteresis_loss_arcmin": hl_c, "rigidity_Nm_per_arcmin": rig_c})
    rep = float((reading.max(axis=0) - reading.min(axis=0)).max()) if len(cycles) > 1 else None
    if rep is None:
        notes.append("one cycle: the repeatability needs two or more")
    keep, cyc = _plot_samples(cycles)
    return HysteresisResult(
        source=src,
        rated_torque_Nm=T_R,
        lost_motion_arcmin=lm,
        hysteresis_loss_arcmin=hl,
        rigidity_Nm_per_arcmin=rig,
        rigidity_halves_Nm_per_arcmin=halves,
        rigidity_range_Nm=(RIGIDITY_FROM * T_R, min(top_pos, top_neg)),
        thresholds_Nm=th,
        k_Nm_per_arcmin=_k_values(mid, lv, th, tops) if th else None,
        repeatability_arcmin=rep,
        cycles_used=len(cycles),
        per_cycle=per_cycle,
        levels={float(t): (float(mean[0, k]), float(mean[1, k]), float(mid[k])) for k, t in enumerate(levels)},
        peak_torque_Nm=(float(max(pos_peaks)), float(-max(neg_peaks))),
        angle_sign=sign,
        centre_deg=float(sign * centre / 60.0),
        rows_read=int(data.get("rows_read", torque.size)),
        rows_used=int(data.get("rows_used", torque.size)),
        repairs=list(data.get("repairs", [])),
        notes=notes,
        loop_torque_Nm=torque[keep].copy(),
        loop_angle_arcmin=angle[keep].copy(),
        loop_cycle=cyc[:: keep.step].copy(),
    )


def _despiked(torque, angle, T_R: float, src: str, notes: list):
    """``(torque, angle, k)`` without the torque spikes (a note says how many), and the smoothing width ``k``;
    a test whose torque does not reach +-50 % ``T_R`` is refused."""
    k_smooth = smoothing_width(torque, T_R)
    spikes = torque_spikes(torque, T_R, k_smooth)
    if spikes.any():
        keep = ~spikes
        torque, angle = torque[keep], angle[keep]
        notes.append(f"removed {int(spikes.sum())} torque spike(s) (a sample more than {SPIKE_FRACTION * 100:g} % T_R and 8 robust "
                     f"sigmas off the smoothed torque)")
    hi, lo = float(torque.max()), float(torque.min())
    if hi < MIN_REACH * T_R or lo > -MIN_REACH * T_R:
        raise TestDataError(
            f"{src}: the torque runs from {lo:.4g} to {hi:.4g} N m and never reaches "
            f"{'+' if hi < MIN_REACH * T_R else '-'}{MIN_REACH * 100:.0f} % of the rated torque (--rated-torque {T_R:g} N m); "
            f"the hysteresis test ramps through +-T_R both ways (check --rated-torque and the torque column's unit)"
        )
    return torque, angle, k_smooth


def _cycles(turns, smooth, src: str, notes: list) -> list:
    """Pairs of branches ``((a, b, rising), (a, b, rising))`` from turning point to turning point."""
    branches = []
    for p, q in zip(turns[:-1], turns[1:]):
        branches.append((int(p), int(q), bool(smooth[q] > smooth[p])))
    n_up = sum(1 for b in branches if b[2])
    n_down = len(branches) - n_up
    if n_up < 1 or n_down < 1:
        raise TestDataError(
            f"{src}: found {len(turns)} turning point(s), {n_up} loading and {n_down} unloading branch(es) between them; "
            f"the hysteresis test needs at least one loading and one unloading branch from turning point to turning point "
            f"(e.g. 0 -> +T_R -> -T_R -> +T_R)"
        )
    cycles = [(branches[j], branches[j + 1]) for j in range(0, len(branches) - 1, 2)]
    if len(branches) % 2:
        notes.append("the last branch has no partner to make a cycle and is not used")
    if turns[0] > 0:
        notes.append(f"the first {turns[0]} samples (from rest to the first turning point: the virgin curve) are not used")
    return cycles


def _read_cycles(cycles, smooth, torque, angle, levels, w: float, src: str) -> np.ndarray:
    """Angle [arcmin] of each cycle's loading (0) and unloading (1) branch at each torque level [N m]."""
    reading = np.empty((len(cycles), 2, len(levels)))
    for c, pair in enumerate(cycles):
        for a, b, rising in pair:
            for k, tau in enumerate(levels):
                v = _read_branch(smooth, torque, angle, a, b, tau, rising, w)
                if v is None:
                    raise TestDataError(
                        f"{src}: the {'loading' if rising else 'unloading'} branch of cycle {c + 1} has fewer than "
                        f"{MIN_WINDOW_SAMPLES} samples within {w:.3g} N m of {tau:.4g} N m: sample faster or ramp slower"
                    )
                reading[c, 0 if rising else 1, k] = v
    return reading


def _centred(reading, angle, lv, notes: list):
    """``(sign, centre, reading, mean, angle)``: readings, their mean over the cycles and the angles [arcmin]
    turned to grow with the torque (``sign`` -1 if they had to be negated) and measured from the loop's
    centre at zero torque, ``centre`` [arcmin]."""
    sign = 1
    mean = reading.mean(axis=0)
    if mean[:, -1].mean() < mean[:, 0].mean():  # the angle must grow with the torque
        sign = -1
        reading = -reading
        angle = -angle
        mean = -mean
        notes.append("the angle falls as the torque rises: read with its sign reversed (or pass --invert-output)")
    k0 = int(np.argmin(np.abs(lv)))
    centre = 0.5 * (mean[0, k0] + mean[1, k0])  # the loop's centre at zero torque: the encoder's zero is arbitrary
    return sign, centre, reading - centre, mean - centre, angle - centre


def _at(curve, lv, tau: float) -> float:
    """``curve`` [arcmin] at the torque level of ``lv`` [N m] nearest to ``tau``."""
    return float(curve[int(np.argmin(np.abs(lv - tau)))])


def _figures(rd, lv, tops):
    """Lost motion, hysteresis loss [arcmin], rigidity and its two halves [N m/arcmin] of the readings
    ``rd`` (branch x level, [arcmin]); ``tops`` = (T_R, top of the positive half, of the negative) [N m]."""
    T_R, top_pos, top_neg = tops
    md = 0.5 * (rd[0] + rd[1])
    lm = _at(md, lv, LOST_MOTION_FRACTION * T_R) - _at(md, lv, -LOST_MOTION_FRACTION * T_R)
    k0 = int(np.argmin(np.abs(lv)))
    hl = float(rd[1, k0] - rd[0, k0])
    lo_t = RIGIDITY_FROM * T_R
    dp, dn = _at(md, lv, top_pos) - _at(md, lv, lo_t), _at(md, lv, -lo_t) - _at(md, lv, -top_neg)
    halves = ((top_pos - lo_t) / dp if dp > 0 else math.inf, (top_neg - lo_t) / dn if dn > 0 else math.inf)
    rig = 0.5 * (halves[0] + halves[1])
    return lm, hl, rig, halves


def _k_values(mid, lv, th, tops) -> tuple:
    """K1, K2, K3 [N m/arcmin]: mid-line secants over 0..T1, T1..T2, T2..T_R, both halves averaged."""
    T_R, top_pos, top_neg = tops
    bounds = [0.0, th[0], th[1], T_R]
    k_vals = []
    for lo_b, hi_b in zip(bounds[:-1], bounds[1:]):
        hi_p = min(hi_b, top_pos)
        hi_n = min(hi_b, top_neg)
        d_p, d_n = _at(mid, lv, hi_p) - _at(mid, lv, lo_b), _at(mid, lv, -lo_b) - _at(mid, lv, -hi_n)
        k_vals.append(0.5 * ((hi_p - lo_b) / d_p + (hi_n - lo_b) / d_n) if d_p > 0 and d_n > 0 else math.inf)
    return tuple(k_vals)


def _plot_samples(cycles):
    """The slice of the used samples kept for the figure (at most about ``PLOT_POINTS``) and the cycle
    number of each used sample."""
    used_lo, used_hi = cycles[0][0][0], cycles[-1][-1][1]
    keep = slice(used_lo, used_hi + 1, max(1, (used_hi - used_lo + 1) // PLOT_POINTS))
    cyc = np.zeros(used_hi + 1 - used_lo, np.int16)
    for c, pair in enumerate(cycles):
        cyc[pair[0][0] - used_lo: pair[-1][1] + 1 - used_lo] = c + 1
    return keep, cyc


def _check_rated(rated):
    try:
        v = float(rated)
    except (TypeError, ValueError):
        raise ConfigError(f"rated_torque_Nm={rated!r}: must be a positive number [N m]") from None
    if not (math.isfinite(v) and v > 0):
        raise ConfigError(f"rated_torque_Nm={rated!r}: must be a positive number [N m]")
    return v


def _check_thresholds(th, T_R):
    if th is None:
        return None
    th = tuple(float(x) for x in th)
    if len(th) != 2 or not all(math.isfinite(x) for x in th) or not (0 < th[0] < th[1] < T_R):
        raise ConfigError(f"thresholds_Nm={','.join(f'{x:g}' for x in th)}: give T1,T2 [N m] with 0 < T1 < T2 < rated torque {T_R:g}")
    return th


def parse_thresholds(text: str | None):
    """``"T1,T2"`` [N m] -> (T1, T2), or None."""
    if text is None:
        return None
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise ConfigError(f"thresholds={text!r}: give two numbers T1,T2 [N m], e.g. 20,60") from None
    if len(vals) != 2:
        raise ConfigError(f"thresholds={text!r}: give two numbers T1,T2 [N m], e.g. 20,60")
    return vals


def analyze_hysteresis(path, rated_torque_Nm: float, thresholds_Nm=None, options: ReadOptions | None = None) -> HysteresisResult:
    """Read a hysteresis test recording and compute its datasheet figures.

    Parameters
    ----------
    path : str, Path or dict
        Recording (CSV, CSV.gz, Parquet; the column mapping of ``rig analyze``: the angle is the output
        column, the torque ``torque_Nm``), or a dict of arrays with those names.
    rated_torque_Nm : float
        ``T_R`` [N m].
    thresholds_Nm : (float, float), optional
        ``T1, T2`` [N m] for K1, K2, K3.
    options : ReadOptions, optional

    Returns
    -------
    HysteresisResult

    Raises
    ------
    TestDataError
        No torque column, torque below 50 % ``T_R``, fewer than one loading and one unloading branch,
        time running backwards, ... (exit code 2 in the CLI).
    ConfigError
        A rated torque or thresholds out of range.
    """
    T_R = _check_rated(rated_torque_Nm)
    _check_thresholds(thresholds_Nm, T_R)
    data = read_test_recording(path, options, angles=("output",), torque=True, what="hysteresis test")
    return analyze_hysteresis_data(data, T_R, thresholds_Nm)
