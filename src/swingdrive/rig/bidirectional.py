"""The bidirectional TE test: transmission accuracy, lost motion in motion, repeatability.

Datasheets state a reducer's *transmission accuracy* (JIS B 6201-style positioning, GB/T 35089) as the
deviation of the output from its nominal angle over one output revolution, the largest positive plus the
largest negative deviation from where the revolution started. The test runs the input forward over at
least one output revolution and back, often several times. With ``phi`` the input (WG) angle, ``eta``
the output angle and ``s i`` the signed ratio (MODEL.md sect. 2), the deviation in the output's own sense
is

    e = s eta - phi / i      (positive = output ahead of nominal in the forward sense),

the same quantity as ``rig analyze``'s TE for a forward run (:func:`~swingdrive.rig.analysis.te_from_angles`
with ``d = +1``), but kept in one fixed frame for both directions so that the runs can be subtracted.
Forward is the sense in which the input angle grows.

* **Runs**: the input's reversals are found as turning points of its angle that it leaves by more than a
  quarter of an output revolution (encoder noise and the dwell at a reversal are far smaller); each run
  between reversals is one direction.
* **The revolution read** is centred in the output angle every run covers, so that a run longer than one
  revolution keeps the reversals (where the input takes up the lost motion) outside it.
* **Resampling**: the samples of every run are averaged in ``bins_per_rev`` bins of its nominal output
  angle ``phi / i`` over the output revolution that every run covers (the bin mean divides the encoder
  noise by the square root of the samples per bin; a bin without samples is interpolated).
* **Transmission accuracy** of a direction: of the mean of its runs, ``max(e - e_start) + max(e_start - e)``
  with ``e_start`` the deviation where that direction's revolution starts (= the peak-to-peak of ``e``);
  the figure stated is the worse direction.
* **Lost motion in motion**: ``e_backward - e_forward`` at the same output angle: what the output gives up
  on reversing under the running load (backlash, elastic wind-up under the load, friction). Its mean over
  the revolution is reported, and its range.
* **Repeatability**: the largest spread (max - min) across runs of one direction at one angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from swingdrive.constants import ARCSEC_PER_DEG  # noqa: E402
from swingdrive.design import PAPER_DESIGN, Design
from swingdrive.rig.analysis import RATIO_TOLERANCE
from swingdrive.rig.sources import ReadOptions
from swingdrive.rig.testio import TestDataError, read_test_recording

REVERSAL_FRACTION = 0.25  # a reversal must be left by a quarter output revolution: jitter is far smaller
ZIGZAG_POINTS = 20000  # the reversal search runs on at most this many decimated points, then is refined
COVERAGE_TOLERANCE_DEG = 0.5  # the common span may fall short of 360 deg by half a degree of output angle
# (a test run to exactly one revolution stops within the controller's position tolerance of it)


@dataclass
class BidirectionalResult:
    """Figures of a bidirectional TE test (angles in arc-seconds)."""

    source: str
    signed_ratio: float
    runs_forward: int
    runs_backward: int
    angle_deg: np.ndarray
    forward_arcsec: np.ndarray  # (runs, bins)
    backward_arcsec: np.ndarray
    transmission_accuracy_arcsec: float
    accuracy_forward_arcsec: float
    accuracy_backward_arcsec: float
    forward_positive_arcsec: float
    forward_negative_arcsec: float
    backward_positive_arcsec: float
    backward_negative_arcsec: float
    difference_arcsec: np.ndarray
    lost_motion_in_motion_arcsec: float
    difference_min_arcsec: float
    difference_max_arcsec: float
    repeatability_arcsec: float | None
    measured_ratio: float
    rows_used: int
    repairs: list
    notes: list = field(default_factory=list)

    def plot(self, path=None):
        """TE [arcsec] of the forward and backward runs over one output revolution and their difference;
        returns the Figure, written to ``path`` if given (:func:`swingdrive.rig.plot_tests.plot_bidirectional`)."""
        from swingdrive.rig.plot_tests import plot_bidirectional

        return plot_bidirectional(self, path)

    def to_dict(self) -> dict:
        """The figures [arcsec], per run, and the data report as JSON values."""
        return {
            "source": self.source,
            "transmission_accuracy_arcsec": self.transmission_accuracy_arcsec,
            "transmission_accuracy_arcmin": self.transmission_accuracy_arcsec / 60.0,
            "forward": {"accuracy_arcsec": self.accuracy_forward_arcsec, "positive_arcsec": self.forward_positive_arcsec,
                        "negative_arcsec": self.forward_negative_arcsec, "runs": self.runs_forward},
            "backward": {"accuracy_arcsec": self.accuracy_backward_arcsec, "positive_arcsec": self.backward_positive_arcsec,
                         "negative_arcsec": self.backward_negative_arcsec, "runs": self.runs_backward},
            "lost_motion_in_motion_arcsec": self.lost_motion_in_motion_arcsec,
            "lost_motion_in_motion_arcmin": self.lost_motion_in_motion_arcsec / 60.0,
            "difference_min_arcsec": self.difference_min_arcsec,
            "difference_max_arcsec": self.difference_max_arcsec,
            "repeatability_arcsec": self.repeatability_arcsec,
            "signed_ratio": self.signed_ratio,
            "measured_ratio": self.measured_ratio,
            "bins_per_rev": int(self.angle_deg.size),
            "data": {"rows_used": self.rows_used, "repairs": list(self.repairs)},
            "notes": list(self.notes),
        }


def find_reversals(angle: np.ndarray, threshold: float) -> np.ndarray:
    """Indices of the turning points of ``angle`` that it leaves by more than ``threshold`` (zigzag)."""
    n = angle.size
    step = max(1, n // ZIGZAG_POINTS)
    idx = np.arange(0, n, step)
    a = angle[idx]
    turns = []  # (decimated index, +1 for a maximum / -1 for a minimum)
    d = 0
    i_ext = 0
    for j in range(1, a.size):
        if d == 0:
            if abs(a[j] - a[i_ext]) > threshold:
                d = 1 if a[j] > a[i_ext] else -1
                i_ext = j
            continue
        if (a[j] - a[i_ext]) * d >= 0:
            i_ext = j
        elif (a[i_ext] - a[j]) * d > threshold:
            turns.append((i_ext, d))
            d, i_ext = -d, j
    out = []
    for j, kind in turns:  # refine in the full-rate data around the decimated extreme
        lo, hi = max(0, idx[j] - step), min(n, idx[j] + step + 1)
        seg = angle[lo:hi]
        out.append(lo + int(np.argmax(seg) if kind > 0 else np.argmin(seg)))
    return np.asarray(out, int)


def analyze_bidirectional_data(data: dict, design: Design = PAPER_DESIGN, *, bins_per_rev: int = 3600) -> BidirectionalResult:
    """Figures of a bidirectional test from read columns (see :func:`analyze_bidirectional`)."""
    src = data["source"]
    phi = np.asarray(data["input_deg"], float)
    eta = np.asarray(data["output_deg"], float)
    si = float(design.signed_ratio)
    i = abs(si)
    s = 1.0 if si > 0 else -1.0
    notes = []
    rev_in = 360.0 * i  # input angle of one output revolution [deg]
    turns = find_reversals(phi, REVERSAL_FRACTION * rev_in)
    bounds = np.concatenate(([0], turns, [phi.size - 1]))
    runs = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        if b - a >= 2:
            runs.append((int(a), int(b), 1 if phi[b] > phi[a] else -1))
    n_f = sum(1 for r in runs if r[2] > 0)
    n_b = len(runs) - n_f
    if n_f < 1 or n_b < 1:
        raise TestDataError(
            f"{src}: the input angle {'never reverses' if len(runs) <= 1 else 'runs one way only'} "
            f"({n_f} forward and {n_b} backward run(s) of more than a quarter output revolution); the bidirectional test "
            f"runs forward over at least one output revolution and back"
        )
    # ratio check on the longest run
    a, b, _ = max(runs, key=lambda r: abs(phi[r[1]] - phi[r[0]]))
    d_out = eta[b] - eta[a]
    measured = (phi[b] - phi[a]) / d_out if d_out != 0 else math.inf
    if not (abs(measured / si - 1.0) <= RATIO_TOLERANCE):
        raise TestDataError(
            f"{src}: the input turns {measured:.5g} times per output turn, the drive's signed ratio is {si:.5g} "
            f"(within {100 * RATIO_TOLERANCE:g} %); check --config, the columns and --invert-output"
        )
    theta = phi / i  # nominal output angle in the output's own sense [deg]
    e = (s * eta - phi / i) * ARCSEC_PER_DEG  # deviation [arcsec]
    lo = max(float(theta[a:b + 1].min()) for a, b, _ in runs)
    hi = min(float(theta[a:b + 1].max()) for a, b, _ in runs)
    if hi - lo < 360.0 - COVERAGE_TOLERANCE_DEG:
        raise TestDataError(
            f"{src}: the runs have {hi - lo:.4g} deg of output angle in common; the transmission accuracy needs every run "
            f"to cover one whole output revolution (360 deg)"
        )
    span = min(360.0, hi - lo)
    if span < 360.0:
        notes.append(f"the runs share {span:.4g} deg of output angle, read as the revolution")
    margin = 0.5 * (hi - lo - span)  # the revolution read is centred in the common span, away from the
    # reversals, where the input first takes up the lost motion while the output stands still
    if margin < 1.0:
        notes.append(f"the revolution read starts {margin:.3g} deg from a reversal: run a little more than one revolution "
                     f"so that the take-up of the lost motion at the reversals stays outside it")
    lo += margin
    grid = lo + (np.arange(bins_per_rev) + 0.5) * (span / bins_per_rev)
    fw, bw = [], []
    delta = span / bins_per_rev
    for a, b, d in runs:
        th, ee = theta[a:b + 1], e[a:b + 1]
        k = np.floor((th - lo) / delta).astype(np.int64)
        ok = (k >= 0) & (k < bins_per_rev)
        cnt = np.bincount(k[ok], minlength=bins_per_rev)
        tot = np.bincount(k[ok], weights=ee[ok], minlength=bins_per_rev)
        has = cnt > 0
        if has.all():
            curve = tot / cnt
        else:  # fewer samples than bins: the bins between samples are interpolated
            curve = np.interp(grid, grid[has], tot[has] / cnt[has])
        (fw if d > 0 else bw).append(curve)
    fw, bw = np.asarray(fw), np.asarray(bw)
    mf, mb = fw.mean(axis=0), bw.mean(axis=0)
    fp, fn = float(mf.max() - mf[0]), float(mf[0] - mf.min())
    bp, bn = float(mb.max() - mb[-1]), float(mb[-1] - mb.min())  # the backward revolution starts at the top end
    diff = mb - mf
    reps = [float((x.max(axis=0) - x.min(axis=0)).max()) for x in (fw, bw) if x.shape[0] > 1]
    rep = max(reps) if reps else None
    if rep is None:
        notes.append("one run each way: the repeatability needs two runs of a direction")
    return BidirectionalResult(
        source=src, signed_ratio=si, runs_forward=n_f, runs_backward=n_b, angle_deg=grid - lo,
        forward_arcsec=fw, backward_arcsec=bw,
        transmission_accuracy_arcsec=max(fp + fn, bp + bn), accuracy_forward_arcsec=fp + fn, accuracy_backward_arcsec=bp + bn,
        forward_positive_arcsec=fp, forward_negative_arcsec=fn, backward_positive_arcsec=bp, backward_negative_arcsec=bn,
        difference_arcsec=diff, lost_motion_in_motion_arcsec=float(diff.mean()),
        difference_min_arcsec=float(diff.min()), difference_max_arcsec=float(diff.max()),
        repeatability_arcsec=rep, measured_ratio=float(measured), rows_used=int(data.get("rows_used", phi.size)),
        repairs=list(data.get("repairs", [])), notes=notes,
    )


def analyze_bidirectional(path, design: Design = PAPER_DESIGN, options: ReadOptions | None = None, *,
                          bins_per_rev: int = 3600) -> BidirectionalResult:
    """Read a bidirectional TE test (time, input and output angle) and compute its figures.

    Parameters
    ----------
    path : str, Path or dict
        Recording (the column mapping of ``rig analyze``), or a dict of arrays.
    design : Design
        Gives the signed ratio ``s i``.
    options : ReadOptions, optional
    bins_per_rev : int
        Points of the common grid over the output revolution [-].

    Returns
    -------
    BidirectionalResult

    Raises
    ------
    TestDataError
        The input never reverses, a run shorter than one output revolution, a ratio that does not match
        the design, time running backwards, ...
    """
    data = read_test_recording(path, options, angles=("input", "output"), torque=False, what="bidirectional test")
    return analyze_bidirectional_data(data, design, bins_per_rev=bins_per_rev)
