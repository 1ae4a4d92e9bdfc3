"""The fast evaluator of the tolerance Monte Carlo: TE metrics of many assemblies as matrix products.

The second stage of :mod:`swingdrive.analysis.tolerance`: from the standardised draws of
:mod:`swingdrive.analysis.tolerance_spec` to the metrics of each assembly, and the slow,
per-assembly path (:func:`direct_metrics`) it is tested against.

Why the Monte Carlo is fast
---------------------------
The ``paper`` and ``linear`` models are linear in the error parameters
(:meth:`swingdrive.te.errors.ErrorSet.to_vector`), so the influence coefficients of a design are
computed once and a chunk of assemblies is one matrix product: draws ``(n, n_params)`` times the
coefficient matrix. For ``loaded`` that matrix is the drive influence ``(n_params, n_phi)``
linearised about the error-free elastic equilibrium at ``[load] torque`` (MODEL.md sect. 9: the
tangent-stiffness-weighted mean of the loaded teeth's TE; the error-free wind-up is left out, the
metrics describe the TE the errors add); the mean, the RMS (a quadratic form with the Gram matrix) and the order
amplitudes (a projection on ``cos``/``sin`` of the ring angle) are linear or quadratic in the
draws and cost ``n_params^2`` per assembly, so only the peak-to-peak and max |TE| need the full
``(n, n_phi)`` product. For ``rigid`` the product is taken against the per-tooth tensor of the
driving (and, for the jam check, returning) teeth, and the maximum over driving teeth is taken
per angle. Chunks are sized from a memory budget (:func:`chunk_size`).

Metrics of one assembly over one ring revolution (invalid points left out): peak-to-peak TE,
max |TE|, RMS of TE (about zero: TE is a deviation from the nominal ring angle), mean TE, and
the amplitude ``2/n |sum TE e^{-i k eta}|`` of chosen orders ``k`` per ring revolution (order 1:
eccentricities; order ``Zk``: the ring's tooth spaces).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from swingdrive.analysis.tolerance_spec import BLOCK, ToleranceSpec, draw_assemblies
from swingdrive.constants import DRIVE_COMBINES, FIRST_ORDER_MODELS, MC_STEP_DEG, MODELS
from swingdrive.exceptions import ConfigError
from swingdrive.te.api import influence_matrix, ring_revolution, transmission_error
from swingdrive.te.combine import JAM_TOL_RAD
from swingdrive.te.errors import ErrorSet
from swingdrive.te.first_order import first_order_coefficients
from swingdrive.validation import check_choice as _choice
from swingdrive.validation import is_integer, is_real

DEFAULT_STEP_DEG = MC_STEP_DEG  # [deg] WG step: 2160 points per ring revolution of the paper drive, ~180 per
# ring tooth space, enough for peak-to-peak within 0.1 % of the 0.5 deg grid (the ~1/n^2 sampling loss)
DEFAULT_CHUNK_MIB = 16.0  # [MiB] per chunk (draws + metrics): ~25 000 assemblies, a task of ~0.2 s,
# fine-grained enough for a progress bar and for spreading over a cluster
MAX_CHUNK = 16 * BLOCK  # assemblies per chunk at most (4096, ~25 ms of work): many chunks keep every
# core busy to the end of a run and the progress bar moving
PRODUCT_BLOCK_MIB = 1.5  # [MiB] buffer of one block of the big product: it stays in a core's L2 cache
# (2 MiB here) between the product and the max/min reductions (measured on the paper drive, 2160 points:
# ~90 rows take the reductions from 5.8 to 3.6 ms per 4096 assemblies, the product within 2 % of its peak)
MODES = MODELS
MC_COMBINES = DRIVE_COMBINES
METRICS = ("peak_to_peak", "max_abs", "rms", "mean")  # the scalar metrics of one assembly [rad]


# --- the fast linear evaluator -------------------------------------------------------------------
@dataclass(frozen=True)
class LinearTE:
    """The drive's TE metrics as matrix products over standardised draws (one design, grid, model).

    Build with :func:`linear_te`; :meth:`scaled` folds the per-parameter tolerances into the
    matrices; :meth:`metrics` evaluates a block of assemblies.
    """

    combine: str
    n_params: int
    n_phi: int  # points of the grid (order amplitudes are normalised by it)
    orders: tuple
    valid: np.ndarray  # (n_phi,) points entering the metrics
    main_T: np.ndarray  # loaded: (K, n_valid); rigid: (K, n_valid * D) driving-tooth columns
    linear_T: np.ndarray  # loaded: (K, 1 + 2 n_orders) mean, cos and sin projections
    gram: np.ndarray  # loaded: (K, r) factor F of the Gram matrix C^T C / n_valid = F F^T: mean square = |z F|^2
    basis: np.ndarray  # rigid: (n_valid, 2 n_orders) cos/sin of k eta (times 2/n_phi)
    n_drive: int = 1  # rigid: driving-tooth columns per angle (padded)
    ret_T: np.ndarray | None = None  # rigid: (K, n_jam_points * R) returning-tooth columns
    n_ret: int = 0
    jam_points: np.ndarray | None = None  # rigid: indices into the valid points having returning teeth

    def scaled(self, scale, rows=None) -> "LinearTE":
        """The evaluator for draws at unit tolerance: parameter rows ``rows`` (default all), each
        multiplied by its tolerance ``scale`` [mm]."""
        rows = np.arange(self.n_params) if rows is None else np.asarray(rows, dtype=int)
        s = np.asarray(scale, dtype=float)[:, None]
        kw = dict(main_T=np.ascontiguousarray(self.main_T[rows] * s), n_params=rows.size)
        if self.combine == "loaded":
            kw.update(linear_T=np.ascontiguousarray(self.linear_T[rows] * s),
                      gram=np.ascontiguousarray(self.gram[rows] * s))
        elif self.ret_T is not None:
            kw.update(ret_T=np.ascontiguousarray(self.ret_T[rows] * s))
        return replace(self, **kw)

    def metrics(self, z: np.ndarray) -> dict:
        """Metrics [rad] of assemblies ``z`` (n, K) (parameter vectors, in mm if not :meth:`scaled`).

        The big product is taken in row blocks of :attr:`block_rows` into one reused buffer, so
        the reductions read it from cache and memory does not grow with ``n``.
        """
        n = z.shape[0]
        no = len(self.orders)
        rows = self.block_rows
        buf = np.empty((min(rows, n), self.main_T.shape[1]))
        hi, lo = np.empty(n), np.empty(n)
        if self.combine == "loaded":
            for a in range(0, n, rows):
                b = min(a + rows, n)
                te = buf[: b - a]
                np.matmul(z[a:b], self.main_T, out=te)  # the one big product
                te.max(axis=1, out=hi[a:b])
                te.min(axis=1, out=lo[a:b])
            lin = z @ self.linear_T
            w = z @ self.gram
            ms = np.square(w, out=w).sum(axis=1)  # in place: the bits of (w * w).sum(axis=1), no temporary
            mean = lin[:, 0]
            c, s = lin[:, 1 : 1 + no], lin[:, 1 + no :]
            jam = None
        else:
            mean, ms = np.empty(n), np.empty(n)
            c, s = np.empty((n, no)), np.empty((n, no))
            jam = np.zeros(n, dtype=bool)
            for a in range(0, n, rows):
                b = min(a + rows, n)
                per = buf[: b - a]
                np.matmul(z[a:b], self.main_T, out=per)
                te = per.reshape(b - a, -1, self.n_drive).max(axis=2)  # most advanced driving tooth
                te.max(axis=1, out=hi[a:b])
                te.min(axis=1, out=lo[a:b])
                mean[a:b] = te.mean(axis=1)
                ms[a:b] = np.einsum("ij,ij->i", te, te) / te.shape[1]
                proj = te @ self.basis
                c[a:b], s[a:b] = proj[:, :no], proj[:, no:]
                if self.ret_T is not None:
                    limit = (z[a:b] @ self.ret_T).reshape(b - a, -1, self.n_ret).min(axis=2)
                    jam[a:b] = (te[:, self.jam_points] > limit + JAM_TOL_RAD).any(axis=1)
        return {
            "peak_to_peak": hi - lo,
            "max_abs": np.maximum(hi, -lo),
            "rms": np.sqrt(np.maximum(ms, 0.0)),
            "mean": mean,
            "orders": np.hypot(c, s),
            "jam": jam,
        }

    @property
    def block_rows(self) -> int:
        """Rows per product block: the buffer stays within :data:`PRODUCT_BLOCK_MIB` (cache-sized).

        A power of two dividing :data:`BLOCK` (or a multiple of it): chunks start on whole blocks,
        so an assembly meets the same product call whatever the chunking, and the BLAS (whose
        kernels may round differently at other block edges) gives it the same bits.
        """
        per_row = 8 * (self.main_T.shape[1] + (0 if self.ret_T is None else self.ret_T.shape[1]))
        rows = max(16, int(PRODUCT_BLOCK_MIB * 2**20) // per_row)
        if rows >= BLOCK:
            return int(min(4096, rows // BLOCK * BLOCK))
        return 1 << (rows.bit_length() - 1)


def default_orders(design) -> tuple:
    """Order 1 (eccentricities: once per ring revolution) and ``Zk`` (one peak per ring tooth space)."""
    return (1, design.ring_teeth)


def wg_grid(design, wg_angle, step_deg):
    """The WG angles [rad] of a run and whether they are the default grid (one ring revolution).

    ``wg_angle=None`` gives one ring revolution at ``step_deg`` [deg]
    (:func:`swingdrive.te.api.ring_revolution`); else the given angles, checked.
    """
    if wg_angle is None:
        return ring_revolution(design, step_deg), True
    phi = np.atleast_1d(np.asarray(wg_angle, dtype=float))
    if phi.ndim != 1 or phi.size < 1 or not np.all(np.isfinite(phi)):
        raise ConfigError("wg_angle: must be a non-empty 1-D array of finite angles [rad]")
    return phi, False


def check_orders(orders, n_phi):
    """``orders`` as a tuple of int, each in ``[1, n_phi // 2]`` (below the grid's Nyquist order)."""
    out = []
    for o in orders:
        if not is_integer(o) or o < 1 or o > n_phi // 2:
            raise ConfigError(f"orders: {o!r} is not an integer in [1, {n_phi // 2}] (per ring revolution, "
                              f"below the grid's Nyquist order)")
        out.append(int(o))
    return tuple(out)


def linear_te(design, wg_angle=None, *, model: str = "linear", combine: str = "loaded", orders=None,
              wg_orders=(), step_deg: float = DEFAULT_STEP_DEG) -> LinearTE:
    """Precompute the matrices of the fast Monte Carlo for one design and angle grid.

    Parameters
    ----------
    design : Design
    wg_angle : array_like, optional
        WG angles [rad]; default one ring revolution at ``step_deg`` [deg]. Order amplitudes
        are only computed on the default grid (they need a whole revolution, evenly sampled).
    model : {"linear", "paper"}
        A first-order model (MODEL.md sect. 6); ``exact`` is not linear, see :func:`monte_carlo`.
    combine : {"loaded", "rigid"}
    orders : sequence of int, optional
        Orders per ring revolution whose amplitudes are reported (default :func:`default_orders`).
    wg_orders : sequence of int
        WG profile harmonic orders in the parameter vector.
    """
    _choice("model", model, FIRST_ORDER_MODELS)
    _choice("combine", combine, MC_COMBINES)
    phi, full_rev = wg_grid(design, wg_angle, step_deg)
    n_phi = phi.size
    if orders is None:
        orders = default_orders(design) if full_rev else ()
    elif not full_rev and len(orders):
        raise ConfigError("orders: amplitudes need the default grid (one ring revolution); pass wg_angle=None")
    orders = check_orders(orders, n_phi)
    eta = phi / design.signed_ratio
    no = len(orders)
    if combine == "loaded":
        inf = influence_matrix(design, phi, model=model, combine="loaded", wg_orders=tuple(wg_orders))
        valid = inf.valid
        if not valid.any():
            raise ConfigError("wg_angle: no point of the grid has a driving tooth")
        cm = inf.coeffs[valid]  # (n_valid, K)
        ev = eta[valid]
        cos_b = np.cos(np.outer(ev, orders)) * (2.0 / n_phi)
        sin_b = np.sin(np.outer(ev, orders)) * (2.0 / n_phi)
        linear = np.concatenate([cm.mean(axis=0)[:, None], cm.T @ cos_b, cm.T @ sin_b], axis=1)
        # mean square over the grid as |z F|^2 with F F^T = C^T C / n (F from the thin SVD of C)
        _, sv, vt = np.linalg.svd(cm, full_matrices=False)
        factor = vt.T * (sv / math.sqrt(cm.shape[0]))
        return LinearTE("loaded", cm.shape[1], n_phi, orders, valid, np.ascontiguousarray(cm.T), linear,
                        np.ascontiguousarray(factor), np.zeros((0, 2 * no)))
    coeffs = first_order_coefficients(design, phi, None, model)
    per = coeffs.matrix(design, tuple(wg_orders))  # (n_phi, n_teeth, K)
    driving = coeffs.valid & coeffs.state.lift
    returning = coeffs.valid & ~coeffs.state.lift
    valid = driving.any(axis=1)
    if not valid.any():
        raise ConfigError("wg_angle: no point of the grid has a driving tooth")
    pts = np.flatnonzero(valid)
    drive_idx = _padded_indices(driving[pts])
    main = per[pts[:, None], drive_idx]  # (n_valid, D, K)
    k = per.shape[2]
    main_T = np.ascontiguousarray(main.reshape(-1, k).T)
    ev = eta[pts]
    basis = np.concatenate([np.cos(np.outer(ev, orders)), np.sin(np.outer(ev, orders))], axis=1) * (2.0 / n_phi)
    has_ret = returning[pts].any(axis=1)
    ret_T, n_ret, jam_points = None, 0, None
    if has_ret.any():
        jam_points = np.flatnonzero(has_ret)
        ret_idx = _padded_indices(returning[pts[jam_points]])
        ret = per[pts[jam_points][:, None], ret_idx]
        ret_T, n_ret = np.ascontiguousarray(ret.reshape(-1, k).T), ret_idx.shape[1]
    return LinearTE("rigid", k, n_phi, orders, valid, main_T, np.zeros((k, 0)), np.zeros((k, k)), basis,
                    drive_idx.shape[1], ret_T, n_ret, jam_points)


def _padded_indices(mask):
    """Per row, the column indices where ``mask`` is True, padded by repeating the first one.

    Repeating a tooth changes neither a maximum nor a minimum over teeth.
    """
    width = int(mask.sum(axis=1).max())
    order = np.argsort(~mask, axis=1, kind="stable")[:, :width]
    count = mask.sum(axis=1)
    pad = np.arange(width)[None, :] >= count[:, None]
    return np.where(pad, order[:, :1], order)


# --- chunks ---------------------------------------------------------------------------------------
def chunk_size(evaluator: LinearTE, chunk_mib: float = DEFAULT_CHUNK_MIB) -> int:
    """Assemblies per chunk: a whole number of blocks whose arrays fit ``chunk_mib`` [MiB].

    A chunk holds its draws, the small products and the metrics (``~8 (3 K + 2 n_orders + 16)``
    bytes per assembly); the big product runs through a fixed buffer (:attr:`LinearTE.block_rows`).
    """
    if not is_real(chunk_mib) or not np.isfinite(chunk_mib) or chunk_mib <= 0:
        raise ConfigError(f"chunk_mib={chunk_mib!r}: must be a positive number of MiB")
    per_assembly = 8 * (3 * evaluator.n_params + 2 * len(evaluator.orders) + 16)
    blocks = int(chunk_mib * 2**20 // (per_assembly * BLOCK))
    return BLOCK * max(1, min(blocks, MAX_CHUNK // BLOCK))


def evaluate_chunk(evaluator: LinearTE, spec: ToleranceSpec, seed: int, start: int, stop: int) -> dict:
    """Metrics of assemblies ``start .. stop-1``; ``evaluator`` from :func:`fast_evaluator`."""
    return evaluator.metrics(draw_assemblies(spec, seed, start, stop, layout="draws"))


def fast_evaluator(base: LinearTE, spec: ToleranceSpec) -> LinearTE:
    """``base`` scaled by the tolerances and permuted to the draw layout of ``spec``."""
    cols = spec.draw_columns
    return base.scaled(spec.scale()[cols], rows=cols)


# --- direct (per-assembly) evaluation --------------------------------------------------------------
def te_metrics(te, valid, ring_angle, orders, n_phi=None) -> dict:
    """Metrics [rad] of one assembly's TE curve (the reference the fast path is tested against).

    Order amplitudes use the FFT of the whole grid (TE 0 where invalid), so they need the
    default grid of one ring revolution.
    """
    te = np.asarray(te, dtype=float)
    v = te[valid]
    out = {"peak_to_peak": float(v.max() - v.min()), "max_abs": float(np.abs(v).max()),
           "rms": float(np.sqrt(np.mean(v**2))), "mean": float(v.mean())}
    if orders:
        spec = np.fft.fft(np.where(valid, te, 0.0))
        out["orders"] = np.array([2.0 * abs(spec[o]) / te.size for o in orders])
    else:
        out["orders"] = np.zeros(0)
    return out


def direct_metrics(design, spec: ToleranceSpec, params, *, model="linear", combine="loaded", wg_angle=None,
                   step_deg=DEFAULT_STEP_DEG, orders=None) -> dict:
    """Metrics of one assembly by the full model (:func:`swingdrive.te.api.transmission_error`).

    ``params`` is the assembly's parameter vector [mm] (draws times :meth:`ToleranceSpec.scale`).
    This is the slow path: used for ``model="exact"`` and to check the fast one.
    """
    phi, full_rev = wg_grid(design, wg_angle, step_deg)
    if orders is None:
        orders = default_orders(design) if full_rev else ()
    errors = ErrorSet.from_vector(design, params, spec.wg_orders)
    if combine == "loaded":  # the TE the errors add, linearised about the loaded equilibrium (MODEL.md sect. 9)
        from swingdrive.load.solver import linearised_loaded_te

        te, valid = linearised_loaded_te(design, errors, phi, model)
        return {**te_metrics(te, valid, phi / design.signed_ratio, tuple(orders)), "jam": None}
    res = transmission_error(design, errors, phi, model=model, combine=combine)
    out = te_metrics(res.te, res.valid, res.ring_angle, tuple(orders))
    out["jam"] = bool(res.jam.any()) if combine == "rigid" else None
    return out
