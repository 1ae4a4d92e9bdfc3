"""Synchronous-average arithmetic on the uniform-angle TE grid of a rig analysis.

:mod:`swingdrive.rig.analysis` resamples the measured TE at equal steps of input angle and lays the
points out as a matrix, one row per whole period (an output revolution, or a hunting period) and one
column per angle bin. This module owns the arithmetic on that matrix that needs no knowledge of the
drive: the linear drift through the period means, the statistics of the raw resampled TE against the
average, the order spectrum of the average (corrected for the resampling's low-pass) and the
uncertainty of its coefficients. Angles and TE values in degrees; NaN marks a resampled point inside
a gap of the recording (excluded from every mean).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

RESOLVED_GAIN = 0.9  # orders whose resampling gain is below this are reported as not resolved


def remove_linear_drift(mat: np.ndarray, mean) -> tuple[float, float]:
    """Remove, in place, the straight line through the period means from every grid point.

    Parameters
    ----------
    mat : ndarray, shape (M, P)
        TE [deg] of ``M >= 2`` whole periods of ``P`` bins each, in grid order.
    mean : callable
        ``np.mean``, or ``np.nanmean`` when ``mat`` holds gap points (NaN).

    Returns
    -------
    (a, b) : float
        The line through the period means, ``a + b m`` [deg] for period ``m``: a periodic TE cannot
        bias it. It is removed as a function of the grid index ``n = m P + c``, so that the average
        does not get a saw-tooth.
    """
    M, P = mat.shape
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a revolution wholly in a gap is skipped
        rev_means = mean(mat, axis=1)
    ok = np.isfinite(rev_means)
    m = np.arange(M, dtype=float)
    b, a = np.polyfit(m[ok], rev_means[ok], 1)
    # line through the revolution means, as a function of the grid index n = m P + c
    mat -= (a - b * (P - 1) / (2.0 * P) + b * m)[:, None]
    mat -= (b / P) * np.arange(P)[None, :]
    return a, b


def raw_statistics(mat: np.ndarray, avg: np.ndarray, has_nan: bool) -> dict:
    """Sums over the raw resampled TE, block-wise to keep the temporaries small.

    Parameters
    ----------
    mat : ndarray, shape (M, P)
        TE [deg] of the whole periods, offset (and drift) removed.
    avg : ndarray, shape (P,)
        Their synchronous average [deg].
    has_nan : bool
        ``mat`` holds gap points (NaN), skipped.

    Returns
    -------
    dict
        ``ssq`` (sum of squares [deg^2]), ``nss`` (sum of squares of ``mat - avg``, the
        non-synchronous part [deg^2]), ``cnt`` (points counted), ``lo``, ``hi`` (extremes [deg]).
    """
    M, P = mat.shape
    ssq = nss = 0.0
    cnt = 0
    lo, hi = math.inf, -math.inf
    B = max(1, (1 << 21) // P)
    for r0 in range(0, M, B):
        sub = mat[r0 : r0 + B]
        if has_nan:
            ssq += float(np.nansum(sub * sub))
            nss += float(np.nansum((sub - avg) ** 2))
            cnt += int(np.count_nonzero(~np.isnan(sub)))
            lo, hi = min(lo, float(np.nanmin(sub))), max(hi, float(np.nanmax(sub)))
        else:
            ssq += float(np.einsum("ij,ij->", sub, sub))
            dev = sub - avg
            nss += float(np.einsum("ij,ij->", dev, dev))
            cnt += sub.size
            lo, hi = min(lo, float(sub.min())), max(hi, float(sub.max()))
    return {"ssq": ssq, "nss": nss, "cnt": cnt, "lo": lo, "hi": hi}


def amplitude_spectrum(avg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Complex spectrum and one-sided amplitudes of a periodic signal.

    Parameters
    ----------
    avg : ndarray, shape (P,)
        One period of the synchronous average [deg].

    Returns
    -------
    spec : ndarray of complex
        ``rfft(avg) / P``: bin ``k`` is the order ``k`` per period.
    amp : ndarray
        Amplitude [deg] of the sinusoid of each order, ``avg = sum amp_k cos(k theta + phase_k)``
        (the mean and, for even ``P``, the Nyquist bin taken once).
    """
    P = avg.size
    spec = np.fft.rfft(avg) / P
    amp = 2.0 * np.abs(spec)
    amp[0] = abs(spec[0])
    if P % 2 == 0:
        amp[-1] = abs(spec[-1])
    return spec, amp


def order_spectrum(avg: np.ndarray, period_revs: int, shift_deg: float, spacing_deg: float, weight: float):
    """Order spectrum of the synchronous average, corrected for the resampling's low-pass.

    Parameters
    ----------
    avg : ndarray, shape (P,)
        The synchronous average over one period of ``period_revs`` output revolutions [deg].
    period_revs : int
        Output revolutions per period [-].
    shift_deg : float
        Ring angle of the first bin [deg]; the phases are referred to ring angle 0.
    spacing_deg : float
        Ring angle between samples of the recording [deg].
    weight : float
        Mean over the grid of ``w (1 - w)``, ``w`` the linear-interpolation weight [-].

    Returns
    -------
    orders_all : ndarray
        Orders per output revolution [-].
    amp : ndarray
        Amplitudes [deg], divided by the resampling gain ``1 - (delta^2 / 2) E[w (1 - w)] k^2``
        (``RigAnalysis.resampling_response``) where it is accurate (at least ``RESOLVED_GAIN``).
    phase : ndarray
        Phases [deg] in ``(-180, 180]``: ``avg = sum amp_k cos(k theta + phase_k)``.
    resolved : ndarray of bool
        Orders whose gain is at least ``RESOLVED_GAIN``; above, the orders are not resolved.
    """
    spec, amp = amplitude_spectrum(avg)
    orders_all = np.arange(spec.size) / period_revs
    gain = 1.0 - 0.5 * math.radians(spacing_deg) ** 2 * weight * orders_all**2
    resolved = gain >= RESOLVED_GAIN
    amp = np.where(resolved, amp / np.where(resolved, gain, 1.0), amp)
    phase = np.degrees(np.angle(spec)) - orders_all * shift_deg
    phase = (phase + 180.0) % 360.0 - 180.0
    return orders_all, amp, phase, resolved


def coefficient_sigma(nonsync_rms: float, samples: float, weight: float) -> float:
    """1-sigma uncertainty [deg] of an order's cosine or sine coefficient.

    Parameters
    ----------
    nonsync_rms : float
        RMS of the non-synchronous part of the resampled TE [deg], taken as white sample noise.
    samples : float
        Samples of the recording over the averaged span [-].
    weight : float
        Mean over the grid of ``w (1 - w)``, ``w`` the linear-interpolation weight [-].

    Returns
    -------
    float
        ``sqrt(2 sigma_s^2 / n_s)`` [deg], ``sigma_s`` the sample-level RMS.
    """
    # White sample noise sigma_s over the n_s samples of the averaged span gives a coefficient the
    # uncertainty sqrt(2 sigma_s^2 / n_s). Linear resampling averages neighbouring samples, which lowers
    # the variance on the grid by the mean of w^2 + (1 - w)^2 (2/3 for uniformly spread weights) without
    # changing the noise at low orders: undo that factor.
    w_factor = 1.0 - 2.0 * weight  # mean of w^2 + (1 - w)^2
    return math.sqrt(2.0 * nonsync_rms**2 / w_factor / samples)
