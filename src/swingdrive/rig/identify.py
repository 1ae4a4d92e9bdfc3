"""Which component errors does a built drive have? Estimated from its measured TE.

The first-order TE model is linear in the component errors (MODEL.md sect. 6):
``TE(theta) = J(theta) p + c``, with ``J`` the influence coefficients of
:func:`swingdrive.te.influence_matrix` [rad per mm], ``p`` the error parameters of
:meth:`swingdrive.te.ErrorSet.to_vector` [mm] (eccentricities as x/y components) and ``c`` the
unknown zero offset of the encoders. Given the measured synchronous average this module solves

    min_p  || W^(1/2) (y - J p - c) ||^2  +  sum_j (p_j / sigma_prior_j)^2

(Tikhonov-regularised least squares; ``lambda_j = 1 / sigma_prior_j^2`` in the whitened problem),
and reports, for each parameter, the estimate, its 1-sigma uncertainty ``sqrt(diag((J^T W J +
Lambda)^-1))``, where the white part of ``W`` is measured from the residual (scaled until the
reduced chi-square is 1, never below the non-synchronous noise), and its
*resolution* ``R_jj`` (the diagonal of ``(J^T W J + Lambda)^-1 J^T W J``: 1 = fixed by the data,
0 = fixed by the prior). A parameter with ``R_jj < 0.5`` is reported as not separable.

Why in the order domain: the residual of a synchronous average is not white. The non-synchronous
noise is (each Fourier coefficient has the variance ``2 sigma^2 / samples``), but the encoders'
own errors are periodic in their shaft angle and survive averaging: the output encoder's (rated
+-10" on the paper's rig) on orders 1 .. H, the input encoder's (+-2") on orders ``i, 2i, .. H i``
divided by ``i``. They are unknown, so they are treated as random harmonics whose coefficients
have the standard deviation ``accuracy / sqrt(2)`` (one harmonic could carry the whole rated
error), which gives the weight ``W`` of each order. Orders where the instruments cannot be
trusted then count for less, instead of biasing the estimate.

Parameters whose influence columns are parallel can only be estimated through one combination and
are merged into it (for a two-lobe WG, rods ``j`` and ``j + Zb/2`` are always in the same phase, as
are ring spaces ``k`` and ``k + Zk/2``: only ``rod_length[j]+rod_length[j+5]`` is observable).
What the data cannot separate beyond that is reported from the singular value decomposition of the
whitened, prior-scaled problem ``W^(1/2) J diag(sigma_prior)``: a direction whose singular value is
below 1 is known better from the prior than from the data ("not separable"), below 10 the data
narrow the prior by less than a factor of 10 ("weakly separable"). Typical findings for the paper's drive under
load (``combine = "loaded"``): the eccentricities of the WG, the ring and the rods have no
first-order influence at all (load sharing among the teeth cancels them), a uniform rod-length
error is almost a pure constant TE (it trades against the zero offset ``c``), and a constant WG
profile error resembles a ring form error.

Frames: the WG angle of the model is taken from the input encoder and the ring angle from the
nominal ``phi / (s i)``; the encoders' zeros must coincide with the members' body frames for the
per-rod and per-space estimates to refer to the right rod or space.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from swingdrive.exceptions import ConfigError
from swingdrive.te.layout import ERROR_KEYS, PAPER_ORDER, layout_of
from swingdrive.validation import is_real

PRIOR_MM = 0.01  # prior scale of every error [mm]: the errors of a machined drive are micrometres
# (the paper studies 0.006 mm); the data overrides this wherever it carries information.
OFFSET_PRIOR_DEG = 1.0  # prior scale of the zero offset [deg]: effectively free
INPUT_ACCURACY_ARCSEC = 2.0  # Wei 2020, sect. 6
OUTPUT_ACCURACY_ARCSEC = 10.0  # Wei 2020, sect. 6
ENCODER_HARMONICS = 3  # encoder errors taken as harmonics 1..3 of the shaft revolution
MAX_POINTS = 4096  # the average is block-averaged to at most this many points (orders up to 2047)
RESPONSE_LIMIT = 0.95  # orders used: where the resampling gain (RigAnalysis.resampling_response) is
# at least 0.95, so that its second-order form is accurate to a fraction of a per cent
RESOLUTION_LIMIT = 0.5  # R_jj below this: the parameter is set by the prior, not the data
NO_INFLUENCE = 1e-9  # a column whose norm is below this fraction of the largest has no influence
MAX_DIRECTIONS = 12  # unseparable directions listed
WEAK_SINGULAR = 10.0  # singular value (prior-scaled) below which a direction is reported as weakly
# separable: the data narrow the prior by less than a factor of 10 there; below 1 it is not separable
MISFIT_RATIO = 10.0  # white residual above 10 x the measurement noise: flagged as a misfit. Calibrated on
# the virtual rig: right models reach 2-5 x (second-order effects, resampling), a wrong motion law 24 x.
# A coarse detector: a wrong rod length or swing coefficient is absorbed by the errors and passes.
MAX_NOISE_ITERATIONS = 20  # fixed-point iterations of the white-noise scale (converges in a few)


@dataclass
class Identification:
    """Estimated component errors. Parameter values in mm (``te_offset`` in rad)."""

    names: list
    groups: list
    estimate: np.ndarray
    sigma: np.ndarray
    resolution: np.ndarray
    identifiable: np.ndarray
    no_influence: list
    unidentifiable: list
    singular_values: np.ndarray
    chi2_reduced: float
    noise_scale: float
    residual_rms_deg: float
    data_rms_deg: float
    n_points: int
    n_orders: int
    prior_mm: float
    regularization: float
    model: str
    combine: str
    design: object = field(repr=False)
    truth: np.ndarray | None = None
    fitted_te_deg: np.ndarray | None = field(default=None, repr=False)
    angle_deg: np.ndarray | None = field(default=None, repr=False)
    expansion: np.ndarray | None = field(default=None, repr=False)
    base_names: list | None = field(default=None, repr=False)
    notes: list = field(default_factory=list)

    def value(self, name: str) -> tuple[float, float]:
        """(estimate, 1-sigma) of parameter ``name`` (a base or a merged name)."""
        if name not in self.names:
            raise ConfigError(f"parameter {name!r}: not among the estimated parameters ({', '.join(self.names)})")
        k = self.names.index(name)
        return float(self.estimate[k]), float(self.sigma[k])

    def base_estimate(self) -> dict:
        """Minimum-norm values of the base parameters (a merged sum split evenly) [mm]."""
        vec = self.expansion @ self.estimate
        return dict(zip(self.base_names, vec))

    def error_set(self):
        """The estimate as a :class:`swingdrive.te.ErrorSet` (parameters not estimated are zero).

        A merged combination is split evenly among its members (the minimum-norm choice); errors
        without first-order influence are zero.
        """
        from swingdrive.te import ErrorSet

        column = {name: k for k, name in enumerate(layout_of(self.design).names)}
        vec = np.zeros(len(column))
        for name, value in self.base_estimate().items():
            if name in column:  # te_offset is no error
                vec[column[name]] = value
        return ErrorSet.from_vector(self.design, vec)

    def errors_table(self) -> dict:
        """The estimate as an ``[errors]`` table (mm, degrees) for a config file."""
        from swingdrive.config.errors import errors_to_table

        return errors_to_table(self.error_set())

    def eccentricities(self) -> list[dict]:
        """Magnitude [mm] and phase [deg] of every estimated eccentricity, with 1-sigma values."""
        lay = layout_of(self.design)
        base = lay.names
        # (y name, name) of each eccentricity's x name; merged combinations have no magnitude and phase of their own
        pairs = {base[cx]: (base[cy], name) for name, cx, cy in lay.positions()}
        out = []
        for k, name in enumerate(self.names):
            if name not in pairs:
                continue
            yname, ename = pairs[name]
            if yname not in self.names:
                continue
            j = self.names.index(yname)
            x, y = self.estimate[k], self.estimate[j]
            sx, sy = self.sigma[k], self.sigma[j]
            mag = math.hypot(x, y)
            ph = math.degrees(math.atan2(y, x))
            if mag > 0:
                s_mag = math.hypot(x * sx, y * sy) / mag
                s_ph = math.degrees(math.hypot(y * sx, x * sy) / mag**2)
            else:
                s_mag, s_ph = math.hypot(sx, sy), 180.0
            out.append({
                "name": ename, "magnitude_mm": mag, "magnitude_sigma_mm": s_mag,
                "phase_deg": ph, "phase_sigma_deg": min(s_ph, 180.0),
                "identifiable": bool(self.identifiable[k] and self.identifiable[j]),
            })
        return out

    def summary(self) -> list[dict]:
        """One row per parameter, values in micrometres (the offset in degrees)."""
        rows = []
        for k, name in enumerate(self.names):
            if name == "te_offset":
                rows.append({"name": name, "value": f"{math.degrees(self.estimate[k]):.5f}", "sigma": f"{math.degrees(self.sigma[k]):.2g}",
                             "unit": "deg", "identifiable": bool(self.identifiable[k])})
            else:
                rows.append({"name": name, "value": f"{self.estimate[k] * 1e3:+.3f}", "sigma": f"{self.sigma[k] * 1e3:.3f}",
                             "unit": "um", "identifiable": bool(self.identifiable[k])})
        return rows

    def plot(self, path=None):
        """The identified errors [mm] with their 1-sigma bars; saved to ``path`` if given. Returns the Figure."""
        from swingdrive.rig.plot import plot_identification

        return plot_identification(self, path)

    def to_dict(self) -> dict:
        """Plain values: each parameter's estimate and standard uncertainty [mm] with its resolution [-], the
        eccentricities, the ``[errors]`` table, the fit's reduced chi-square and residual RMS [deg]."""
        return {
            "model": self.model,
            "combine": self.combine,
            "parameters": [
                {"name": n, "group": g, "estimate_mm": float(e), "sigma_mm": float(s), "resolution": float(r), "identifiable": bool(i)}
                for n, g, e, s, r, i in zip(self.names, self.groups, self.estimate, self.sigma, self.resolution, self.identifiable)
            ],
            "eccentricities": self.eccentricities(),
            "no_influence": list(self.no_influence),
            "unidentifiable": list(self.unidentifiable),
            "errors_table": self.errors_table(),
            "chi2_reduced": self.chi2_reduced,
            "white_residual_over_noise": self.noise_scale,
            "residual_rms_deg": self.residual_rms_deg,
            "data_rms_deg": self.data_rms_deg,
            "n_points": self.n_points,
            "n_orders": self.n_orders,
            "prior_mm": self.prior_mm,
            "regularization": self.regularization,
            "notes": ["te_offset is in rad; every other parameter in mm"] + list(self.notes),
        }


def _real_fourier(x, kmax):
    """Rows: order 0 (mean), then a_k, b_k of ``a_k cos + b_k sin`` for k = 1..kmax. Works on columns."""
    n = x.shape[0]
    X = np.fft.rfft(x, axis=0) / n
    parts = [X[:1].real, 2.0 * X[1 : kmax + 1].real, -2.0 * X[1 : kmax + 1].imag]
    return np.concatenate(parts, axis=0)


def _describe(vec, names, tol=0.15):
    """A readable description of a parameter direction: uniform groups, then the largest terms."""
    vec = np.asarray(vec, float)
    if vec[np.argmax(np.abs(vec))] < 0:
        vec = -vec
    big = np.abs(vec) >= tol * np.abs(vec).max()
    bases: dict[str, list[int]] = {}
    for k, name in enumerate(names):
        bases.setdefault(name.split("[")[0], []).append(k)
    terms = []
    used = np.zeros(len(names), bool)
    for base, idx in bases.items():
        if len(idx) > 1 and big[idx].all():
            v = vec[idx]
            if np.all(np.sign(v) == np.sign(v[0])) and np.ptp(v) <= 0.25 * np.abs(v).max():
                terms.append((abs(v).sum(), f"{np.mean(v):+.2f} x uniform {base}[all {len(idx)}]"))
                used[idx] = True
    rest = [k for k in np.argsort(-np.abs(vec)) if big[k] and not used[k]]
    for k in rest[:5]:
        terms.append((abs(vec[k]), f"{vec[k]:+.2f} {names[k]}"))
    more = len(rest) - 5
    terms.sort(key=lambda t: -t[0])
    text = " ".join(t for _, t in terms)
    text += f" (+{more} smaller terms)" if more > 0 else ""
    if "te_offset" in names:
        k = names.index("te_offset")
        if not big[k] and abs(vec[k]) > 1e-3 * np.abs(vec).max():
            text += ", against the zero offset (te_offset)"
    return text


def _merge_parallel(Jw, norms, dead, names, groups, tol=1e-8):
    """Group parameters with parallel influence columns.

    Returns ``T`` (n_base x n_merged), the minimum-norm expansion ``p_base = T q`` of the merged
    parameters ``q``, with their names and groups. Parameters without influence are dropped.
    """
    live = np.flatnonzero(~dead)
    U = Jw[:, live] / norms[live]
    gram = U.T @ U
    assigned = np.zeros(live.size, bool)
    cols, out_names, out_groups = [], [], []
    for a in range(live.size):
        if assigned[a]:
            continue
        members = np.flatnonzero((np.abs(gram[a]) > 1.0 - tol) & ~assigned)
        assigned[members] = True
        idx = live[members]
        c = np.sign(gram[a, members]) * norms[idx] / norms[live[a]]  # q = sum c_k p_k
        col = np.zeros(len(names))
        col[idx] = c / np.sum(c * c)  # minimum-norm p for a given q
        cols.append(col)
        if idx.size == 1:
            out_names.append(names[idx[0]])
        else:
            terms = []
            for k, ck in zip(idx, c):
                sign = "-" if ck < 0 else "+"
                mag = "" if abs(abs(ck) - 1.0) < 1e-6 else f"{abs(ck):.3g} "
                terms.append(f"{sign}{mag}{names[k]}")
            text = "".join(terms)
            out_names.append(text[1:] if text.startswith("+") else text)
        out_groups.append(groups[idx[0]])
    T = np.stack(cols, axis=1) if cols else np.zeros((len(names), 0))
    return T, out_names, out_groups


def _combination_coefficients(T):
    """Rows ``c`` with ``q = c . p_base`` for each merged parameter (the pseudo-inverse of T)."""
    if T.shape[1] == 0:
        return np.zeros((0, T.shape[0]))
    return T.T / np.sum(T * T, axis=0)[:, None]


def identify_errors(analysis, design, *, groups=None, prior_mm: float = PRIOR_MM, regularization: float | None = None,
                    model: str = "linear", combine: str = "loaded", input_accuracy_arcsec: float = INPUT_ACCURACY_ARCSEC,
                    output_accuracy_arcsec: float = OUTPUT_ACCURACY_ARCSEC, encoder_harmonics: int = ENCODER_HARMONICS,
                    max_points: int = MAX_POINTS, truth=None) -> Identification:
    """Estimate component errors from a measured synchronous average.

    Parameters
    ----------
    analysis : RigAnalysis
        The measured TE (:func:`swingdrive.rig.analysis.analyze_recording`).
    design : Design
        The drive (same signed ratio as the analysis).
    groups : list of str, optional
        Error groups to estimate (keys of :data:`swingdrive.te.ERROR_GROUPS`); default all.
    prior_mm : float
        Prior scale of every error [mm]; the regularisation is ``lambda = 1 / prior_mm^2``.
    regularization : float, optional
        Instead of ``prior_mm``: ``lambda`` relative to the largest eigenvalue of ``J^T W J``.
    model, combine : str
        Influence coefficients from :func:`swingdrive.te.influence_matrix` (``linear``/``paper``,
        ``loaded``/``single``).
    input_accuracy_arcsec, output_accuracy_arcsec : float
        Rated accuracies of the encoders [arcsec] (Wei 2020, sect. 6: 2 and 10).
    encoder_harmonics : int
        Harmonics per shaft revolution of the encoders' errors [-].
    max_points : int
        Points of the average used (block means) [-].
    truth : array_like, optional
        Injected values of the base parameters (``influence_matrix`` names of the estimated groups,
        then the offset), mapped to the merged parameters and kept for plots and tests.

    Returns
    -------
    Identification
    """
    groups = _check_inputs(analysis, design, groups, prior_mm, regularization, input_accuracy_arcsec,
                           output_accuracy_arcsec)
    y, theta, factor = _block_means(analysis, max_points)
    J, offset, base_names, base_groups = _model_columns(analysis, design, theta, model, combine, groups)
    prob = _order_domain(analysis, design, y, J, offset, factor, input_accuracy_arcsec, output_accuracy_arcsec,
                         encoder_harmonics)
    y = prob.y
    prior_full = np.full(len(base_names), float(prior_mm))
    prior_full[-1] = math.radians(OFFSET_PRIOR_DEG)
    norms = np.linalg.norm(prob.Jw, axis=0)
    dead = norms < NO_INFLUENCE * norms.max()
    # Parameters whose influence columns are parallel act only through one combination (e.g. rods
    # j and j + Zb/2 of a two-lobe WG are always in the same phase): merge them into that combination.
    T, names, pgroups = _merge_parallel(prob.Jw, norms, dead, base_names, base_groups)
    Jw = prob.Jw @ T if T.shape[1] else np.zeros((prob.yw.size, 0))
    # prior of a merged parameter q = sum c_k p_k: variance sum c_k^2 prior_k^2
    C = _combination_coefficients(T)
    prior = np.sqrt((C**2) @ (prior_full**2))
    G = Jw.T @ Jw
    g_max = float(np.linalg.eigvalsh(G).max())
    if regularization is not None:
        Lam = np.full(len(names), regularization * g_max)
        prior = 1.0 / np.sqrt(Lam)
    else:
        Lam = 1.0 / prior**2
    lam_rel = float(np.median(Lam[:-1]) / g_max) if len(names) > 1 else float("nan")
    fit = _fit_with_measured_noise(Jw, prob, Lam)
    sigma = np.sqrt(np.diag(fit.cov))
    res_diag = np.diag(fit.R).copy()
    sv, weak = _weak_directions(fit.Jw * prior[None, :], names)
    n = y.size
    fitted = np.fft.irfft(np.fft.rfft((J @ T) @ fit.p) * np.concatenate([prob.gain, np.ones(n // 2 + 1 - prob.gain.size)]), n=n)
    fitted -= fitted.mean()
    y0 = y - y.mean()
    tr = None if truth is None else np.asarray(truth, float)
    return Identification(
        names=names,
        groups=pgroups,
        estimate=fit.p,
        sigma=sigma,
        resolution=res_diag,
        identifiable=res_diag >= RESOLUTION_LIMIT,
        no_influence=[base_names[k] for k in np.flatnonzero(dead)],
        unidentifiable=weak,
        singular_values=sv,
        chi2_reduced=fit.chi2,
        noise_scale=math.sqrt(fit.noise_scale),
        residual_rms_deg=float(np.degrees(np.sqrt(np.mean((y0 - fitted) ** 2)))),
        data_rms_deg=float(np.degrees(np.sqrt(np.mean(y0 * y0)))),
        n_points=n,
        n_orders=int(np.flatnonzero(prob.use)[-1]) if prob.use.any() else 0,
        prior_mm=float(prior_mm),
        regularization=lam_rel,
        model=model,
        combine=combine,
        design=design,
        truth=None if tr is None else _combination_coefficients(T) @ tr,
        expansion=T,
        base_names=base_names,
        notes=_notes(groups, fit.noise_scale),
        fitted_te_deg=np.degrees(fitted),
        angle_deg=np.degrees(theta),
    )


def _check_inputs(analysis, design, groups, prior_mm, regularization, input_accuracy_arcsec, output_accuracy_arcsec):
    """Check the options of :func:`identify_errors`; returns ``groups`` (None: every group)."""
    if abs(analysis.signed_ratio - design.signed_ratio) > 1e-12:
        raise ConfigError(f"design: signed ratio {design.signed_ratio:g} differs from the analysis' {analysis.signed_ratio:g}")
    if not (isinstance(prior_mm, (int, float)) and math.isfinite(prior_mm) and prior_mm > 0):
        raise ConfigError(f"prior_mm={prior_mm!r}: must be a positive number [mm]")
    for name, value in (("input_accuracy_arcsec", input_accuracy_arcsec), ("output_accuracy_arcsec", output_accuracy_arcsec)):
        if not is_real(value) or not (math.isfinite(value) and value >= 0):
            raise ConfigError(f"{name}={value!r}: must be a finite number >= 0 [arcsec]")
    if groups is not None and len(groups) == 0:
        raise ConfigError("groups=[]: give at least one error group (None: all)")
    if regularization is not None and not (math.isfinite(regularization) and regularization > 0):
        raise ConfigError(f"regularization={regularization!r}: must be a positive number")
    if groups is not None:
        for g in groups:
            if g not in ERROR_KEYS:
                raise ConfigError(f"groups: unknown error group {g!r}; choose from {', '.join(PAPER_ORDER)}")
    return groups


def _block_means(analysis, max_points):
    """The synchronous average [rad] and its output angles [rad], block-averaged by a power of 2 ``factor``
    to at most ``max_points`` points."""
    y = np.radians(np.asarray(analysis.sync_te_deg, float))
    theta = np.radians(np.asarray(analysis.angle_deg, float))
    P = y.size
    factor = 1
    while P // factor > max_points and P % (factor * 2) == 0:
        factor *= 2
    if factor > 1:
        y = y.reshape(-1, factor).mean(axis=1)
        theta = theta.reshape(-1, factor).mean(axis=1)
    return y, theta, factor


def _model_columns(analysis, design, theta, model, combine, groups):
    """Influence columns [rad/mm] of the estimated groups' parameters at ``theta``, then the zero offset's
    column (ones); the loaded drive's error-free TE (``offset``, or zeros); base names and groups."""
    from swingdrive.te import influence_matrix

    n = theta.size
    inf = influence_matrix(design, theta * design.signed_ratio, model=model, combine=combine)
    J = np.asarray(inf.coeffs, float)
    period = 2 * np.pi * analysis.period_revs
    if not np.all(inf.valid):
        ok = np.asarray(inf.valid, bool)
        if ok.sum() < 4:
            raise ConfigError(f"model={model!r}, combine={combine!r}: the influence coefficients are invalid almost everywhere")
        J = np.stack([np.interp(theta, theta[ok], J[ok, k], period=period) for k in range(J.shape[1])], axis=1)
    offset = np.zeros(n) if inf.offset is None else np.asarray(inf.offset, float)
    if inf.offset is not None and not np.all(inf.valid):
        ok = np.asarray(inf.valid, bool)
        offset = np.interp(theta, theta[ok], offset[ok], period=period)
    names, pgroups = list(inf.names), list(inf.groups)
    keep = [k for k, g in enumerate(pgroups) if groups is None or g in groups]
    base_names = [names[k] for k in keep] + ["te_offset"]
    base_groups = [pgroups[k] for k in keep] + ["offset"]
    J = np.concatenate([J[:, keep], np.ones((n, 1))], axis=1)
    return J, (None if inf.offset is None else offset), base_names, base_groups


@dataclass
class _OrderProblem:
    """The fit in the order domain: Fourier rows of the orders used, weighted by ``w = 1 / sqrt(var)``."""

    y: np.ndarray  # the average with the loaded drive's error-free TE removed [rad]
    Jw: np.ndarray  # weighted model rows
    yw: np.ndarray  # weighted data rows
    w: np.ndarray
    var: np.ndarray  # variance of each row: white noise + encoder errors [rad^2]
    white_rows: np.ndarray  # the white part of var
    gain: np.ndarray  # resampling and block-mean gain of each order
    use: np.ndarray  # orders used


def _order_domain(analysis, design, y, J, offset, factor, input_accuracy_arcsec, output_accuracy_arcsec,
                  encoder_harmonics) -> _OrderProblem:
    """Model and data as real Fourier coefficients, filtered as the measurement is, with the variance of
    each coefficient (module docstring: why in the order domain)."""
    n = y.size
    P = n * factor
    kmax = n // 2 - 1
    JF = _real_fourier(J, kmax)
    # the measured average is the TE filtered by the resampling (RigAnalysis.resampling_response):
    # filter the model alike, and the block means of `factor` bins too
    orders_f = np.arange(kmax + 1) / analysis.period_revs
    x = 2.0 * np.pi * orders_f * analysis.period_revs / P  # phase step of each order per bin
    with np.errstate(invalid="ignore", divide="ignore"):
        block = np.where(x > 0, np.sin(factor * x / 2.0) / (factor * np.sin(x / 2.0)), 1.0)  # mean of `factor` bins
    gain = analysis.resampling_response(orders_f) * block
    gain_rows = np.concatenate([gain[:1], gain[1:], gain[1:]])
    JF = JF * gain_rows[:, None]
    # ``loaded``: the linearised model is ``offset + J p + c``, the offset the error-free drive's TE at the
    # load torque (its wind-up and its mesh-stiffness ripple, ~2" on the paper's rig at 20 N·m). It is no
    # error of this drive: take it, filtered as the measurement is, from the data before the fit (left in,
    # its ripple on the mesh orders would be fitted as ring and rod errors)
    if offset is not None:
        offset = offset - offset.mean()  # its mean trades against the zero offset c anyway
        y = y - np.fft.irfft(np.fft.rfft(offset) * np.concatenate([gain, np.ones(n // 2 + 1 - gain.size)]), n=n)
    yF = _real_fourier(y[:, None], kmax)[:, 0]
    # use only the orders where that (second-order) gain is accurate
    use = gain >= RESPONSE_LIMIT
    use_rows = np.concatenate([use[:1], use[1:], use[1:]])
    # variance of every Fourier coefficient: non-synchronous noise + the encoders' systematic errors
    white = math.radians(analysis.amplitude_sigma_deg) ** 2
    white = max(white, (1e-9 * max(np.sqrt(np.mean(y * y)), 1e-12)) ** 2)
    orders = np.arange(kmax + 1) / analysis.period_revs
    var_k = np.full(kmax + 1, white)
    white_k = var_k.copy()
    acc_out = math.radians(output_accuracy_arcsec / 3600.0)
    acc_in = math.radians(input_accuracy_arcsec / 3600.0) / abs(design.signed_ratio)
    for h in range(1, encoder_harmonics + 1):
        for order, acc in ((h, acc_out), (h * abs(design.signed_ratio), acc_in)):
            k = np.flatnonzero(np.isclose(orders, order))
            var_k[k] += acc * acc / 2.0
    var = np.concatenate([var_k[:1], var_k[1:], var_k[1:]])
    JF, yF, var = JF[use_rows], yF[use_rows], var[use_rows]
    w = 1.0 / np.sqrt(var)
    white_rows = np.concatenate([white_k[:1], white_k[1:], white_k[1:]])[use_rows]
    return _OrderProblem(y, JF * w[:, None], yF * w, w, var, white_rows, gain, use)


@dataclass
class _Fit:
    p: np.ndarray
    cov: np.ndarray
    R: np.ndarray
    Jw: np.ndarray  # model rows weighted with the measured noise
    chi2: float
    noise_scale: float


def _fit_with_measured_noise(Jw, prob: _OrderProblem, Lam) -> _Fit:
    """Regularised least squares with the white part of the residual measured, not assumed.

    The non-synchronous noise sets a floor, and model mismatch (the data obey the exact geometry, the
    fit is first order) adds to it. The white variance is scaled until the reduced chi-square is 1
    (never below the noise floor); the encoder terms keep their rated size.
    """
    w, yw = prob.w, prob.yw
    enc_rows = prob.var - prob.white_rows
    noise_scale = 1.0
    for _ in range(MAX_NOISE_ITERATIONS):
        wk = 1.0 / np.sqrt(noise_scale * prob.white_rows + enc_rows)
        Jw_s = Jw * (wk / w)[:, None]
        yw_s = yw * (wk / w)
        G = Jw_s.T @ Jw_s
        A = G + np.diag(Lam)
        Ainv = np.linalg.inv(A)
        p = Ainv @ (Jw_s.T @ yw_s)
        R = Ainv @ G
        resid = yw_s - Jw_s @ p
        dof = max(1.0, yw_s.size - float(np.trace(R)))
        chi2 = float(resid @ resid) / dof
        if abs(chi2 - 1.0) < 0.02 or (chi2 < 1.0 and noise_scale == 1.0):
            break
        noise_scale = max(1.0, noise_scale * chi2)
    return _Fit(p, Ainv, R, Jw_s, chi2, noise_scale)


def _weak_directions(Z, names):
    """Singular values of the prior-scaled whitened problem ``Z`` and the directions below
    :data:`WEAK_SINGULAR` (below 1: the data cannot separate them)."""
    _, sv, Vt = np.linalg.svd(Z, full_matrices=False)
    weak = []
    for k in (np.flatnonzero(sv < WEAK_SINGULAR)[::-1][:MAX_DIRECTIONS] if sv.size else []):
        weak.append({
            "kind": "not separable" if sv[k] < 1.0 else "weakly separable",
            "singular_value": float(sv[k]),
            "description": _describe(Vt[k], names),
        })
    n_weak = int(np.count_nonzero(sv < WEAK_SINGULAR))
    if n_weak > MAX_DIRECTIONS:
        weak.append({"kind": "more", "singular_value": float("nan"),
                     "description": f"... and {n_weak - MAX_DIRECTIONS} more weak directions"})
    return sv, weak


def _notes(groups, noise_scale) -> list:
    notes = []
    if groups is not None:
        left = [g for g in PAPER_ORDER if g not in groups]
        notes.append(
            f"only {', '.join(groups)} estimated: {', '.join(left)} are assumed zero. An error outside the estimated "
            "groups is absorbed by similar ones and biases them beyond their uncertainty, without necessarily raising "
            "the residual (a constant WG profile error looks like a uniform ring form/radial error)"
        )
    if noise_scale > MISFIT_RATIO**2:
        notes.append(f"the white residual is {math.sqrt(noise_scale):.3g} x the measurement noise: the model does not "
                     "explain the data well (errors not in the model, wrong config, misaligned encoder zeros)")
    return notes
