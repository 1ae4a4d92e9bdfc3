"""Measured TE against the model: the check of Wei 2020, sect. 6 ("the maximum difference between
the theoretical data and the experimental data is 0.02 deg").

The measured synchronous average (:class:`~swingdrive.rig.analysis.RigAnalysis`) and the model TE
of a config are compared over one period of the drive (one ring revolution for the paper's drive):

1. the model is evaluated over the period (:func:`swingdrive.rig.virtual.model_curve`),
   interpolated onto the measured bins (nominal ring angle from the input encoder) and smoothed by
   the same resampling response as the measurement (a triangle of one sample spacing);
2. both are made zero-mean (the measured TE carries an unknown zero offset, so only the variation
   can be compared);
3. the phase is aligned by circular cross-correlation: the model is shifted in ring angle by the
   lag that maximises the correlation (refined below one bin by a parabola through the peak). This
   absorbs an unknown angular offset between the encoders' zeros and the members' body frames. A
   12-fold pattern matches itself every 30 deg, so the search can be limited (``max_shift_deg``);
4. reported: max and RMS of the difference, Pearson correlation, the shift.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swingdrive.exceptions import ConfigError

PAPER_MAX_DIFF_DEG = 0.02  # Wei 2020, sect. 6: measured and computed TE differ by at most 0.02 deg


@dataclass
class Comparison:
    """Measured and model TE on the same ring-angle bins [deg], and how well they agree."""

    model: str
    combine: str
    angle_deg: np.ndarray
    measured_deg: np.ndarray
    model_deg: np.ndarray
    shift_deg: float
    aligned: bool
    max_diff_deg: float
    rms_diff_deg: float
    correlation: float
    measured_peak_to_peak_deg: float
    model_peak_to_peak_deg: float
    period_revs: int
    paper_max_diff_deg: float = PAPER_MAX_DIFF_DEG

    def plot(self, path=None):
        """Measured and model TE [arcsec] and their difference; saved to ``path`` if given. Returns the Figure."""
        from swingdrive.rig.plot import plot_comparison

        return plot_comparison(self, path)

    def to_dict(self) -> dict:
        """Plain values: the model, the phase shift [deg], the max and RMS differences [deg] and [arcsec], the
        correlation [-], both peak-to-peaks [deg] and the paper's 0.02 deg criterion (Wei 2020, sect. 6)."""
        return {
            "model": self.model,
            "combine": self.combine,
            "shift_deg": self.shift_deg,
            "aligned": self.aligned,
            "max_diff_deg": self.max_diff_deg,
            "rms_diff_deg": self.rms_diff_deg,
            "max_diff_arcsec": self.max_diff_deg * 3600.0,
            "rms_diff_arcsec": self.rms_diff_deg * 3600.0,
            "correlation": self.correlation,
            "measured_peak_to_peak_deg": self.measured_peak_to_peak_deg,
            "model_peak_to_peak_deg": self.model_peak_to_peak_deg,
            "paper_max_diff_deg": self.paper_max_diff_deg,
            "paper_criterion_met": bool(self.max_diff_deg <= self.paper_max_diff_deg),
        }


TIE_RTOL = 1e-3  # cross-correlation peaks within 0.1 % of the best are ties: below the noise of a
# synchronous average, and far below the drop to a genuinely worse alignment


def align_by_cross_correlation(measured, model, max_shift_bins=None):
    """Lag ``k`` [bins, fractional] such that ``model`` shifted by ``k`` best matches ``measured``.

    Both are periodic sequences of the same length ``P``; the shifted model is
    ``model(theta - k * delta)``. The peak of the circular cross-correlation (via FFT) is refined
    by a parabola through it and its neighbours. A periodic model matches itself at several lags;
    peaks within :data:`TIE_RTOL` of the best resolve to the smallest shift, so that a drive whose
    encoder zeros agree with the model is compared unshifted.
    """
    m = np.asarray(measured, float) - np.mean(measured)
    g = np.asarray(model, float) - np.mean(model)
    P = m.size
    xc = np.fft.irfft(np.fft.rfft(m) * np.conj(np.fft.rfft(g)), n=P)  # xc[k] = sum m[n] g[n - k]
    lags = np.arange(P)
    lags = np.where(lags > P // 2, lags - P, lags)
    if max_shift_bins is not None:
        xc = np.where(np.abs(lags) <= max_shift_bins, xc, -np.inf)
    best = xc.max()
    peaks = (xc >= np.roll(xc, 1)) & (xc >= np.roll(xc, -1)) & (xc >= best - TIE_RTOL * abs(best))
    cand = np.flatnonzero(peaks)
    k = int(cand[np.argmin(np.abs(lags[cand]))]) if cand.size else int(np.argmax(xc))
    y0, y1, y2 = xc[(k - 1) % P], xc[k], xc[(k + 1) % P]
    frac = 0.0
    if np.isfinite(y0) and np.isfinite(y2) and (y0 - 2 * y1 + y2) < 0:
        frac = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    return float(lags[k] + frac)


def shift_periodic(values, shift_bins: float):
    """``values`` (periodic, length P) delayed by ``shift_bins`` (fractional) by Fourier interpolation."""
    v = np.asarray(values, float)
    P = v.size
    k = np.arange(P // 2 + 1)
    spec = np.fft.rfft(v) * np.exp(-2j * np.pi * k * shift_bins / P)
    if P % 2 == 0:
        spec[-1] = spec[-1].real * np.cos(np.pi * shift_bins)  # Nyquist term stays real
    return np.fft.irfft(spec, n=P)


def compare_with_model(analysis, design, errors, *, model: str = "exact", combine: str = "loaded",
                       align: bool = True, max_shift_deg: float | None = None, step_deg: float | None = None) -> Comparison:
    """Compare a measured synchronous average with the model TE of ``design`` and ``errors``.

    Parameters
    ----------
    analysis : RigAnalysis
        The measured TE (:func:`swingdrive.rig.analysis.analyze_recording`).
    design : Design
        Must be the design the analysis used (same ratio).
    errors : ErrorSet
        The drive's errors (a config's ``[errors]`` parsed by :func:`swingdrive.config.errors_from_table`).
    model, combine : str
        TE model and combination of the teeth.
    align : bool
        Shift the model by the cross-correlation lag (else compare as is).
    max_shift_deg : float, optional
        Largest shift searched [deg of ring angle]; default: the whole period.
    step_deg : float, optional
        WG step of the model curve [deg] (default :data:`swingdrive.rig.virtual.MODEL_STEP_DEG`).

    Returns
    -------
    Comparison
    """
    from swingdrive.rig.virtual import MODEL_STEP_DEG, model_curve

    if abs(analysis.signed_ratio - design.signed_ratio) > 1e-12:
        raise ConfigError(f"design: signed ratio {design.signed_ratio:g} differs from the analysis' {analysis.signed_ratio:g}")
    if max_shift_deg is not None and not (math.isfinite(max_shift_deg) and max_shift_deg >= 0):
        raise ConfigError(f"max_shift_deg={max_shift_deg!r}: must be a number >= 0 [deg]")
    curve = model_curve(design, errors, model=model, combine=combine, step_deg=step_deg or MODEL_STEP_DEG)
    theta = np.radians(analysis.angle_deg)
    phi = theta * design.signed_ratio
    te_model = np.degrees(np.interp(np.mod(phi, curve["period"]), np.append(curve["wg_angle"], curve["period"]),
                                    np.append(curve["te"], curve["te"][0])))
    te_model = te_model - te_model.mean()
    meas = analysis.sync_te_deg - analysis.sync_te_deg.mean()
    P = meas.size
    # the measured average is the TE smoothed by the resampling: smooth the model alike
    k = np.arange(P // 2 + 1) / analysis.period_revs
    te_model = np.fft.irfft(np.fft.rfft(te_model) * analysis.resampling_response(k), n=P)
    delta = 360.0 * analysis.period_revs / P
    shift_bins = 0.0
    if align:
        lim = None if max_shift_deg is None else max_shift_deg / delta
        shift_bins = align_by_cross_correlation(meas, te_model, lim)
        te_model = shift_periodic(te_model, shift_bins)
    diff = meas - te_model
    sm, sg = np.std(meas), np.std(te_model)
    corr = float(np.mean((meas - meas.mean()) * (te_model - te_model.mean())) / (sm * sg)) if sm > 0 and sg > 0 else float("nan")
    return Comparison(
        model=model,
        combine=combine,
        angle_deg=analysis.angle_deg.copy(),
        measured_deg=meas,
        model_deg=te_model,
        shift_deg=float(shift_bins * delta),
        aligned=align,
        max_diff_deg=float(np.max(np.abs(diff))),
        rms_diff_deg=float(np.sqrt(np.mean(diff * diff))),
        correlation=corr,
        measured_peak_to_peak_deg=float(np.ptp(meas)),
        model_peak_to_peak_deg=float(np.ptp(te_model)),
        period_revs=analysis.period_revs,
    )
