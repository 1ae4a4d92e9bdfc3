"""From tolerances to the distribution of transmission error over many built drives.

The question an engineer asks before releasing drawings: if every part is made anywhere inside
its tolerance, how much TE will the drives we build show, and what fraction of them meets the
accuracy budget? This module answers it by Monte Carlo over assemblies.

What a tolerance means (the ``[tolerances]`` table)
---------------------------------------------------
- A *scalar* error (swing-rod length, WG profile constant or harmonic, ring form, radial and
  pitch errors) is a signed deviation. ``distribution = "normal"`` reads the tolerance ``t`` as
  the process's three-sigma band (mean 0, sigma ``t/3``, :data:`NORMAL_SIGMAS`): the usual
  reading of a drawing tolerance for a capable process (Cp = 1, 99.73 % of parts in tolerance).
  ``"uniform"`` spreads the deviation evenly on ``[-t, t]``: the pessimistic reading when
  nothing is known about the process but that parts are inspected to the limits.
- An *eccentricity* (WG, swing-rod pivot, ring) is a position tolerance: the drawing says the
  centre lies within a circle of radius ``t`` about its nominal place, and says nothing about
  direction. The offset vector is therefore drawn uniformly over that disc (radius ``t sqrt(U)``,
  direction uniform), not as two independent ``+-t`` components, which would allow offsets up to
  ``t sqrt 2`` in the corners of a square the drawing does not permit.
- A WG profile harmonic ``a cos(n psi - p)`` takes its amplitude from the entry's distribution
  and a phase uniform on ``[0, 2 pi)``: the orientation of a form error on the cam is random.
- Per-rod and per-tooth-space errors are drawn independently for each rod and each space: each
  rod and each tooth space is a separately made feature.

An empty or absent ``[tolerances]`` is the paper's study condition (Wei 2020, sect. 5): 0.006 mm
on each of the six errors, scalar errors normal. In a non-empty table an omitted error is exact
(tolerance 0). An optional ``cost`` per entry is the factor ``c_k`` of the allocation cost model
``c_k / t_k`` (:mod:`swingdrive.analysis.allocation`).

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
per angle. Chunks are sized from a memory budget; above ``store_limit`` assemblies the
per-assembly results are not kept either but folded into exact, mergeable accumulators and a
fine histogram (:class:`StreamStats`), so memory is bounded whatever the sample count.

Reproducibility
---------------
Assemblies are drawn in blocks of :data:`BLOCK`; block ``b`` draws from its own PCG64 stream
seeded by ``SeedSequence(seed, spawn_key=(b,))`` (the ``b``-th child of ``SeedSequence(seed)``).
Assembly ``i`` is therefore the same drive whatever the chunk size, the scheduler or the number
of workers, and the allocation optimiser sees the same assemblies at every trial tolerance
(common random numbers: draws are made at unit tolerance and scaled).

Metrics of one assembly over one ring revolution (invalid points left out): peak-to-peak TE,
max |TE|, RMS of TE (about zero: TE is a deviation from the nominal ring angle), mean TE, and
the amplitude ``2/n |sum TE e^{-i k eta}|`` of chosen orders ``k`` per ring revolution (order 1:
eccentricities; order ``Zk``: the ring's tooth spaces).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import stats

from swingdrive.analysis.defaults import DEFAULT_SAMPLES
from swingdrive.constants import DRIVE_COMBINES, FIRST_ORDER_MODELS, MC_STEP_DEG, MODELS
from swingdrive.exceptions import ConfigError
from swingdrive.te.api import influence_matrix, ring_revolution, transmission_error
from swingdrive.te.combine import JAM_TOL_RAD
from swingdrive.te.errors import ERROR_KEYS, PAPER_ERROR_MM, ErrorSet, parameter_names
from swingdrive.te.first_order import first_order_coefficients
from swingdrive.validation import check_choice as _choice
from swingdrive.validation import is_integer, is_real, require_number

DISTRIBUTIONS = ("normal", "uniform")
NORMAL_SIGMAS = 3.0  # a tolerance is +-3 sigma of a normal process: Cp = 1, 99.73 % of parts inside
DEFAULT_STEP_DEG = MC_STEP_DEG  # [deg] WG step: 2160 points per ring revolution of the paper drive, ~180 per
# ring tooth space, enough for peak-to-peak within 0.1 % of the 0.5 deg grid (the ~1/n^2 sampling loss)
BLOCK = 256  # assemblies per random stream: the unit of reproducibility (chunks are whole blocks)
DEFAULT_CHUNK_MIB = 16.0  # [MiB] per chunk (draws + metrics): ~25 000 assemblies, a task of ~0.2 s,
# fine-grained enough for a progress bar and for spreading over a cluster
MAX_CHUNK = 16 * BLOCK  # assemblies per chunk at most (4096, ~25 ms of work): many chunks keep every
# core busy to the end of a run and the progress bar moving
PRODUCT_BLOCK_MIB = 1.5  # [MiB] buffer of one block of the big product: it stays in a core's L2 cache
# (2 MiB here) between the product and the max/min reductions (measured on the paper drive, 2160 points:
# ~90 rows take the reductions from 5.8 to 3.6 ms per 4096 assemblies, the product within 2 % of its peak)
MODES = MODELS
MC_COMBINES = DRIVE_COMBINES


# --- tolerance specification -----------------------------------------------------------------
@dataclass(frozen=True)
class ToleranceItem:
    """One toleranced feature family: its draw law and the parameter columns it fills.

    ``columns`` has shape ``(m,)`` for scalar items (one independent draw per column) and
    ``(m, 2)`` for polar items (eccentricity x/y, harmonic cos/sin), one independent draw per row.
    """

    group: str  # error group (one of ERROR_KEYS)
    name: str  # e.g. "rod_length", "ring_profile.radial", "wg_profile.harmonics[0]"
    law: str  # "normal" | "uniform" | "disc"
    polar: bool  # True: a 2-vector of random direction; law gives its length
    tolerance: float  # [mm]
    columns: np.ndarray

    @property
    def n_draws(self) -> int:
        return int(self.columns.shape[0])


@dataclass(frozen=True)
class ToleranceSpec:
    """Validated tolerances of one design, mapped onto the TE parameter vector.

    Attributes
    ----------
    items : tuple of ToleranceItem, in the order of :data:`ERROR_KEYS` (fixes the random streams).
    n_params : int, length of the parameter vector (:func:`swingdrive.te.errors.parameter_names`).
    wg_orders : tuple of int, WG profile harmonic orders carried in the parameter vector.
    costs : dict group -> cost factor ``c_k``.
    """

    items: tuple
    n_params: int
    wg_orders: tuple = ()
    costs: dict = field(default_factory=dict)

    @property
    def groups(self) -> tuple:
        """Error groups with a positive tolerance, in the order of :data:`ERROR_KEYS`."""
        present = {it.group for it in self.items if it.tolerance > 0}
        return tuple(g for g in ERROR_KEYS if g in present)

    def group_tolerance(self, group: str) -> float:
        """The group's tolerance [mm]: the largest of its entries (what allocation scales)."""
        tols = [it.tolerance for it in self.items if it.group == group]
        if not tols:
            raise ConfigError(f"group={group!r}: has no tolerance entry")
        return max(tols)

    def scale(self) -> np.ndarray:
        """Per-parameter tolerance [mm], shape ``(n_params,)``; 0 for untoleranced parameters."""
        out = np.zeros(self.n_params)
        for it in self.items:
            out[it.columns.ravel()] = it.tolerance
        return out

    def with_group_tolerances(self, tolerances: dict) -> "ToleranceSpec":
        """A copy with group ``k``'s entries scaled so that its tolerance becomes ``tolerances[k]``.

        Entries of one group keep their ratios (e.g. ring form : radial : pitch).
        """
        factors = {}
        for g, t in tolerances.items():
            t = require_number(t, f"tolerance[{g}]", unit="mm", allow_negative=False)
            ref = self.group_tolerance(g)
            if ref <= 0:
                raise ConfigError(f"tolerance[{g}]: the group has tolerance 0 and cannot be scaled")
            factors[g] = t / ref
        items = tuple(replace(it, tolerance=it.tolerance * factors.get(it.group, 1.0)) for it in self.items)
        return replace(self, items=items)

    # --- draws at unit tolerance ----------------------------------------------------------
    @property
    def draw_columns(self) -> np.ndarray:
        """Parameter index of each column of :meth:`draw_standard` (items in order, polar x then y)."""
        cols = [it.columns.T.ravel() if it.polar else it.columns for it in self.items]
        return np.concatenate(cols).astype(int) if cols else np.zeros(0, dtype=int)

    def draw_standard(self, rng: np.random.Generator, n: int, out: np.ndarray | None = None) -> np.ndarray:
        """Draws at unit tolerance, ``(n, len(draw_columns))``, item by item in contiguous columns.

        The fast path works in this layout (the influence matrices are permuted to it once)
        so that filling a block is slicing, not scattering.
        """
        width = sum(it.n_draws * (2 if it.polar else 1) for it in self.items)
        z = np.empty((n, width)) if out is None else out
        k = 0
        for it in self.items:  # in place where possible: the same numbers as the plain expressions
            m = it.n_draws
            if it.polar:
                if it.law == "disc":
                    radius = rng.random((n, m))
                    np.sqrt(radius, out=radius)
                else:
                    radius = _scalar_draw(rng, it.law, (n, m))
                angle = rng.random((n, m))
                angle *= 2.0 * np.pi
                trig = np.cos(angle)
                np.multiply(radius, trig, out=z[:, k : k + m])
                np.multiply(radius, np.sin(angle, out=trig), out=z[:, k + m : k + 2 * m])
                k += 2 * m
            else:
                _scalar_draw(rng, it.law, (n, m), out=z[:, k : k + m])
                k += m
        return z

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Standardised draws ``(n, n_params)`` in parameter order (multiply by :meth:`scale` for mm)."""
        z = np.zeros((n, self.n_params))
        z[:, self.draw_columns] = self.draw_standard(rng, n)
        return z

    def uniform_layout(self) -> tuple[list, list]:
        """Names and groups of the independent U(0, 1) inputs behind the draws (toleranced items only)."""
        names, groups = [], []
        for it in self.items:
            if it.tolerance <= 0:
                continue
            for d in range(it.n_draws):
                tags = ("radius", "angle") if it.polar else ("value",)
                for tag in tags:
                    names.append(f"{it.name}[{d}].{tag}")
                    groups.append(it.group)
        return names, groups

    def from_uniform(self, u: np.ndarray) -> np.ndarray:
        """Standardised draws ``(n, n_params)`` from U(0, 1) inputs laid out as :meth:`uniform_layout`.

        Inverse-CDF transforms: normal ``Phi^-1(u) / 3``, uniform ``2u - 1``, disc radius
        ``sqrt(u)``, polar direction ``2 pi u``. Same laws as :meth:`draw`.
        """
        u = np.asarray(u, dtype=float)
        eps = 1e-12  # keeps Phi^-1 finite at u = 0 or 1 (a 7-sigma draw, not an infinite one)
        u = np.clip(u, eps, 1.0 - eps)
        z = np.zeros((u.shape[0], self.n_params))
        k = 0
        for it in self.items:
            if it.tolerance <= 0:
                continue
            m = it.n_draws
            if it.polar:
                ur, ua = u[:, k : k + 2 * m : 2], u[:, k + 1 : k + 2 * m : 2]
                radius = np.sqrt(ur) if it.law == "disc" else _scalar_from_uniform(it.law, ur)
                angle = 2.0 * np.pi * ua
                z[:, it.columns[:, 0]] = radius * np.cos(angle)
                z[:, it.columns[:, 1]] = radius * np.sin(angle)
                k += 2 * m
            else:
                z[:, it.columns] = _scalar_from_uniform(it.law, u[:, k : k + m])
                k += m
        if k != u.shape[1]:
            raise ConfigError(f"uniform inputs have {u.shape[1]} columns, expected {k}")
        return z

    def to_dict(self) -> dict:
        out = {}
        for it in self.items:
            out[it.name] = {"tolerance_mm": it.tolerance, "distribution": it.law, "count": it.n_draws}
        return {"entries": out, "costs": dict(self.costs)}


def default_tolerance_spec(design) -> ToleranceSpec:
    """The paper's study condition (Wei 2020, sect. 5) as a :class:`ToleranceSpec` of ``design``.

    0.006 mm (:data:`~swingdrive.te.errors.PAPER_ERROR_MM`) on each of the six errors: the
    eccentricities as position tolerances (disc), the WG profile constant, rod lengths and the
    ring's form, radial and pitch errors normal (three-sigma band), every cost factor 1. It is what
    an empty ``[tolerances]`` table means (:func:`swingdrive.config.tolerances_from_table`).
    """
    col = {n: i for i, n in enumerate(parameter_names(design))}
    zb, zk = design.movable_teeth, design.ring_teeth
    t, law = PAPER_ERROR_MM, "normal"

    def item(group, name, law_, polar, cols):
        return ToleranceItem(group, name, law_, polar, t, np.asarray(cols))

    items = (
        item("wg_eccentricity", "wg_eccentricity", "disc", True, [[col["wg_ecc_x"], col["wg_ecc_y"]]]),
        item("wg_profile", "wg_profile.constant", law, False, [col["wg_profile_const"]]),
        item("rod_eccentricity", "rod_eccentricity", "disc", True,
             [[col[f"rod_ecc_x[{j}]"], col[f"rod_ecc_y[{j}]"]] for j in range(zb)]),
        item("rod_length", "rod_length", law, False, [col[f"rod_length[{j}]"] for j in range(zb)]),
        item("ring_eccentricity", "ring_eccentricity", "disc", True, [[col["ring_ecc_x"], col["ring_ecc_y"]]]),
        item("ring_profile", "ring_profile.form", law, False, [col["ring_form"]]),
        item("ring_profile", "ring_profile.radial", law, False, [col[f"ring_radial[{k}]"] for k in range(zk)]),
        item("ring_profile", "ring_profile.pitch", law, False, [col[f"ring_pitch[{k}]"] for k in range(zk)]),
    )
    return ToleranceSpec(items, len(col), (), {key: 1.0 for key in ERROR_KEYS})


def tolerance_spec_of(tolerances, design) -> ToleranceSpec:
    """``tolerances`` itself, or the paper's default (:func:`default_tolerance_spec`) for ``None``.

    The analyses take parsed tolerances only: a ``[tolerances]`` table is parsed by
    :func:`swingdrive.config.tolerances_from_table` (or ``Config.tolerance_spec()``).
    """
    if tolerances is None:
        return default_tolerance_spec(design)
    if not isinstance(tolerances, ToleranceSpec):
        raise ConfigError(f"tolerances={type(tolerances).__name__}: give a ToleranceSpec (parse a [tolerances] "
                          "table with swingdrive.config.tolerances_from_table) or None for the paper's tolerances")
    if tolerances.n_params != len(parameter_names(design, tolerances.wg_orders)):
        raise ConfigError(f"tolerances: made for a parameter vector of {tolerances.n_params}, this design has "
                          f"{len(parameter_names(design, tolerances.wg_orders))}: parse them for this design")
    return tolerances


def _scalar_draw(rng, law, shape, out=None):
    x = rng.standard_normal(shape) if law == "normal" else rng.random(shape)
    if out is None:
        out = x
    if law == "normal":
        return np.divide(x, NORMAL_SIGMAS, out=out)
    np.multiply(x, 2.0, out=out)
    out -= 1.0
    return out


def _scalar_from_uniform(law, u):
    if law == "normal":
        from scipy.special import ndtri

        return ndtri(u) / NORMAL_SIGMAS
    return 2.0 * u - 1.0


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


def _grid(design, wg_angle, step_deg):
    if wg_angle is None:
        return ring_revolution(design, step_deg), True
    phi = np.atleast_1d(np.asarray(wg_angle, dtype=float))
    if phi.ndim != 1 or phi.size < 1 or not np.all(np.isfinite(phi)):
        raise ConfigError("wg_angle: must be a non-empty 1-D array of finite angles [rad]")
    return phi, False


def _check_orders(orders, n_phi):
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
    phi, full_rev = _grid(design, wg_angle, step_deg)
    n_phi = phi.size
    if orders is None:
        orders = default_orders(design) if full_rev else ()
    elif not full_rev and len(orders):
        raise ConfigError("orders: amplitudes need the default grid (one ring revolution); pass wg_angle=None")
    orders = _check_orders(orders, n_phi)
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


# --- random streams and chunks -----------------------------------------------------------------
def block_rng(seed: int, block: int) -> np.random.Generator:
    """The PCG64 stream of block ``block``: child ``block`` of ``SeedSequence(seed)``."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(block,))))


def draw_assemblies(spec: ToleranceSpec, seed: int, start: int, stop: int, *, layout: str = "params") -> np.ndarray:
    """Standardised draws of assemblies ``start .. stop-1`` (unit tolerance: times :meth:`ToleranceSpec.scale`).

    ``start`` is a multiple of :data:`BLOCK`. Every block is drawn whole and cut, so assembly ``i``
    is the same whatever the chunking and the sample count. ``layout="params"`` gives
    ``(n, n_params)`` in parameter order, ``"draws"`` the columns of :meth:`ToleranceSpec.draw_standard`.
    """
    if start % BLOCK:
        raise ValueError(f"start={start}: must be a multiple of BLOCK={BLOCK}")
    cols = spec.draw_columns
    z = np.empty((stop - start, cols.size))
    tmp = np.empty((BLOCK, cols.size))
    for b in range(start // BLOCK, -(-stop // BLOCK)):
        a = b * BLOCK - start
        n = min(BLOCK, stop - b * BLOCK)
        if n == BLOCK:
            spec.draw_standard(block_rng(seed, b), BLOCK, out=z[a : a + BLOCK])
        else:  # the last, partial block: drawn whole and cut (assembly i never depends on the count)
            z[a : a + n] = spec.draw_standard(block_rng(seed, b), BLOCK, out=tmp)[:n]
    if layout == "draws":
        return z
    out = np.zeros((stop - start, spec.n_params))
    out[:, cols] = z
    return out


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


# --- results and statistics ------------------------------------------------------------------------
METRICS = ("peak_to_peak", "max_abs", "rms", "mean")
QUANTILES = ((0.50, "p50"), (0.95, "p95"), (0.99, "p99"))  # the percentiles every summary reports
DEFAULT_CONFIDENCE = 0.95


class Cancelled(Exception):
    """Raised by a progress ``callback`` of :func:`monte_carlo` to stop a run (any exception does)."""


@dataclass
class ToleranceResult:
    """Metrics of the simulated assemblies [rad] and the settings that produced them.

    Attributes
    ----------
    peak_to_peak, max_abs, rms, mean : ndarray (samples,) [rad], or None when streamed
    orders : tuple of int; order_amplitude : ndarray (samples, n_orders) [rad], or None when streamed
    jam : ndarray of bool (samples,) or None: ``rigid`` only, an assembly jams at some angle.
    stats : StreamStats or None: the mergeable accumulators of a streamed run (``samples`` above
        ``store_limit``), which then replace the per-assembly arrays.
    """

    model: str
    combine: str
    samples: int
    seed: int
    orders: tuple
    peak_to_peak: np.ndarray | None
    max_abs: np.ndarray | None
    rms: np.ndarray | None
    mean: np.ndarray | None
    order_amplitude: np.ndarray | None
    jam: np.ndarray | None
    spec: ToleranceSpec
    info: dict = field(default_factory=dict)
    stats: "StreamStats | None" = None

    @property
    def streamed(self) -> bool:
        """True when only the accumulators were kept (no per-assembly arrays)."""
        return self.stats is not None

    def _not_stored(self, what):
        return ConfigError(f"{what}: the per-assembly values of this run were not kept (samples={self.samples} > "
                           f"store_limit={self.info.get('store_limit')}); pass csv= to monte_carlo to keep every row, "
                           f"or a larger store_limit")

    def metric(self, name: str) -> np.ndarray:
        _choice("metric", name, METRICS)
        if self.streamed:
            raise self._not_stored(f"metric={name!r}")
        return getattr(self, name)

    def yield_at(self, spec_rad: float, confidence: float = DEFAULT_CONFIDENCE) -> dict:
        """``P(peak_to_peak <= spec)`` with a Wilson interval; see :func:`yield_estimate`.

        A streamed run counted the yield for the ``spec_rad`` given to :func:`monte_carlo` only.
        """
        if not self.streamed:
            return yield_estimate(self.peak_to_peak, spec_rad, confidence)
        spec_rad = _check_spec(spec_rad)
        _check_confidence(confidence)
        counted = self.stats.spec_rad
        if counted is None or not math.isclose(spec_rad, counted, rel_tol=1e-12, abs_tol=0.0):
            have = "no spec" if counted is None else f"spec={counted:g} rad only"
            raise ConfigError(f"spec={spec_rad:g} rad: this streamed run counted its yield for {have}; "
                              f"pass spec_rad={spec_rad:g} to monte_carlo")
        return _wilson(self.stats.within, self.stats.n, confidence)

    def plot(self, spec_rad: float | None = None, fig=None):
        """Histogram and CDF of the peak-to-peak TE [arcsec], with the budget ``spec_rad`` [rad] if given.

        Returns the matplotlib Figure (:func:`swingdrive.plot.tolerance_plots.plot_tolerance_distribution`).
        """
        from swingdrive.plot.tolerance_plots import plot_tolerance_distribution

        return plot_tolerance_distribution(self, spec_rad=spec_rad, fig=fig)

    def to_dict(self, spec_rad: float | None = None) -> dict:
        """The settings of the run and its :meth:`summary` (statistics in degrees), as plain values."""
        return {"model": self.model, "combine": self.combine, "samples": self.samples, "seed": self.seed,
                "orders": list(self.orders), "streamed": self.streamed, "summary": self.summary(spec_rad)}

    def summary(self, spec_rad: float | None = None, confidence: float = DEFAULT_CONFIDENCE) -> dict:
        """Statistics in degrees: ``{"samples", "peak_to_peak_deg": {...}, "max_abs_deg": {...}, ...}``.

        ``spec_rad`` defaults to the budget given to :func:`monte_carlo` (if any). A streamed run
        adds ``"streamed": True`` and, per metric, ``"percentile_resolution"``: the histogram bin
        width [deg] within which its percentiles and their intervals are known.
        """
        if spec_rad is None:
            spec_rad = self.info.get("spec_rad")
        out = {"samples": self.samples, "seed": self.seed, "model": self.model, "combine": self.combine}
        if self.streamed:
            out["streamed"] = True
            to_deg = 180.0 / math.pi
            for j, name in enumerate(METRICS):
                out[f"{name}_deg"] = self.stats.distribution_summary(j, confidence, to_deg)
            out["orders_deg"] = {str(o): self.stats.distribution_summary(len(METRICS) + k, confidence, to_deg)
                                 for k, o in enumerate(self.orders)}
            if self.stats.jam is not None:
                out["jam_fraction"] = self.stats.jam / self.stats.n
        else:
            for name in METRICS:
                out[f"{name}_deg"] = distribution_summary(np.degrees(self.metric(name)), confidence)
            out["orders_deg"] = {str(o): distribution_summary(np.degrees(self.order_amplitude[:, k]), confidence)
                                 for k, o in enumerate(self.orders)}
            if self.jam is not None:
                out["jam_fraction"] = float(self.jam.mean())
        if spec_rad is not None:
            y = self.yield_at(spec_rad, confidence)
            out["spec_arcsec"] = math.degrees(spec_rad) * 3600.0
            out["yield"] = y["yield"]
            out["yield_ci"] = y["ci"]
        out.update({k: v for k, v in self.info.items() if k in ("exact_check",)})
        return out

    def histogram(self, name: str = "peak_to_peak", bins: int = 100) -> tuple[np.ndarray, np.ndarray]:
        """``(counts, edges [rad])`` of a metric's distribution (for plots).

        Stored runs bin the values; streamed runs merge the fine histogram's bins into about
        ``bins`` (the under/overflow counts of a streamed run, if any, are left out).
        """
        if not self.streamed:
            v = self.metric(name)
            return np.histogram(v, bins=bins)
        return self.stats.coarse_histogram(METRICS.index(name), bins)

    def write_csv(self, path) -> None:
        """One row per assembly: index and every metric in arc-seconds."""
        if self.streamed:
            raise self._not_stored("write_csv")
        part = {k: getattr(self, k) for k in METRICS}
        part.update(orders=self.order_amplitude, jam=self.jam)
        with CsvRows(path, self.orders, self.jam is not None) as out:
            out.write(0, part)


class CsvRows:
    """Per-assembly rows in arc-seconds, written chunk by chunk (``with CsvRows(path, orders, jam) as w``).

    Columns: ``assembly``, each metric, each order amplitude, and ``jam`` (rigid). Values carry 6
    significant digits (0.001" on a 60" peak-to-peak: finer than any TE rig resolves).
    """

    def __init__(self, path, orders, jam: bool):
        self.path, self.orders, self.jam = path, tuple(orders), bool(jam)
        self.fh = None

    def __enter__(self):
        self.fh = open(self.path, "w", newline="")
        head = ["assembly"] + [f"{m}_arcsec" for m in METRICS] + [f"order_{o}_arcsec" for o in self.orders]
        if self.jam:
            head.append("jam")
        self.fh.write(",".join(head) + "\r\n")  # the csv module's line ending (RFC 4180)
        return self

    def write(self, start: int, part: dict) -> None:
        """Rows of assemblies ``start .. start + n - 1`` from one chunk's metrics [rad]."""
        to_as = 180.0 / math.pi * 3600.0
        n = part["peak_to_peak"].shape[0]
        cols = [np.arange(start, start + n, dtype=float)] + [part[m] * to_as for m in METRICS]
        cols += [part["orders"][:, k] * to_as for k in range(len(self.orders))]
        fmt = ["%d"] + ["%.6g"] * (len(cols) - 1)
        if self.jam:
            cols.append(part["jam"].astype(float))
            fmt.append("%d")
        np.savetxt(self.fh, np.column_stack(cols), fmt=fmt, delimiter=",", newline="\r\n")

    def __exit__(self, *exc):
        self.fh.close()
        return False


def _bootstrap_ranks(n: int, q: float, confidence: float) -> tuple[int, int, int]:
    """Ranks (1-based) of the ``q``-quantile and of its exact bootstrap interval in a sample of ``n``.

    In a bootstrap resample of size ``N`` the number of values at or below the ``j``-th order
    statistic ``x_(j)`` is Binomial(``N``, ``j/N``); the resample's ``q``-quantile (inverted-CDF
    definition, rank ``k = ceil(q N)``) is at or below ``x_(j)`` exactly when that count reaches
    ``k``. So the bootstrap distribution of the quantile is known in closed form and its
    ``alpha/2`` and ``1 - alpha/2`` points are order statistics.
    """
    alpha = 1.0 - confidence
    k = max(1, math.ceil(q * n - 1e-12))
    half = int(10 * math.sqrt(n * q * (1 - q)) + 10)
    j = np.arange(max(1, k - half), min(n, k + half) + 1)
    cdf = stats.binom.sf(k - 1, n, j / n)  # P(quantile* <= x_(j))
    lo = int(j[np.searchsorted(cdf, alpha / 2.0)]) if cdf[-1] >= alpha / 2 else n
    hi_pos = np.searchsorted(cdf, 1.0 - alpha / 2.0)
    hi = int(j[hi_pos]) if hi_pos < j.size else n
    return k, lo, hi


def quantile_ci(values, q: float, confidence: float = DEFAULT_CONFIDENCE) -> tuple[float, float]:
    """Bootstrap percentile interval of the ``q``-quantile, computed exactly (infinitely many resamples).

    The interval's ends are order statistics (:func:`_bootstrap_ranks`): the same interval as the
    resampling percentile bootstrap, without its resampling noise and in ``O(N log N)`` for any ``N``.
    """
    x = np.sort(np.asarray(values, dtype=float))
    if x.size == 0:
        return (float("nan"), float("nan"))
    _, lo, hi = _bootstrap_ranks(x.size, q, confidence)
    return float(x[lo - 1]), float(x[hi - 1])


def distribution_summary(values, confidence: float = DEFAULT_CONFIDENCE) -> dict:
    """Mean, std, min, max and the 50/95/99 % points of a sample, with confidence intervals.

    The mean's interval is the normal one (``z sigma / sqrt N``); the percentiles' intervals are
    the exact bootstrap intervals of :func:`quantile_ci`.
    """
    _check_confidence(confidence)
    v = np.asarray(values, dtype=float)
    n = v.size
    mean = float(v.mean())
    std = float(v.std(ddof=1)) if n > 1 else 0.0
    out = _mean_part(n, mean, std, confidence)
    out.update(min=float(v.min()), max=float(v.max()))
    for q, name in QUANTILES:
        out[name] = float(np.quantile(v, q))
        out[f"{name}_ci"] = list(quantile_ci(v, q, confidence))
    return out


def _mean_part(n, mean, std, confidence):
    z = stats.norm.ppf(0.5 + confidence / 2.0)
    half = z * std / math.sqrt(n)
    return {"mean": mean, "std": std, "mean_ci": [mean - half, mean + half]}


def yield_estimate(peak_to_peak, spec_rad: float, confidence: float = DEFAULT_CONFIDENCE) -> dict:
    """Fraction of assemblies with peak-to-peak TE <= ``spec_rad`` [rad], with a Wilson score interval."""
    spec_rad = _check_spec(spec_rad)
    _check_confidence(confidence)
    v = np.asarray(peak_to_peak)
    return _wilson(int(np.count_nonzero(v <= spec_rad)), v.size, confidence)


def _wilson(count: int, n: int, confidence: float) -> dict:
    """Yield ``count / n`` with its Wilson score interval (Wilson 1927)."""
    p = count / n
    z = stats.norm.ppf(0.5 + confidence / 2.0)
    den = 1.0 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return {"yield": p, "ci": [max(0.0, mid - half), min(1.0, mid + half)], "samples": n}


def _check_spec(spec_rad):
    spec_rad = require_number(spec_rad, "spec", unit="rad", allow_negative=False)
    if spec_rad <= 0:
        raise ConfigError(f"spec={spec_rad:g}: the peak-to-peak TE budget must be positive")
    return spec_rad


def _check_confidence(confidence):
    if not is_real(confidence) or not 0.0 < confidence < 1.0:
        raise ConfigError(f"confidence={confidence!r}: must lie strictly between 0 and 1")


MAX_SAMPLES = 10**10  # assemblies: about a day at 1e5 per second on one machine; a larger count is a typo


def _check_samples(samples, name="samples"):
    if not is_integer(samples) or samples < 1:
        raise ConfigError(f"{name}={samples!r}: must be an integer >= 1")
    if samples > MAX_SAMPLES:
        raise ConfigError(f"{name}={samples:.3g}: must be at most {MAX_SAMPLES:.0e} assemblies (split the run)")
    return int(samples)


def _check_seed(seed):
    if not is_integer(seed) or seed < 0:
        raise ConfigError(f"seed={seed!r}: must be an integer >= 0")
    return int(seed)


# --- streamed statistics -----------------------------------------------------------------------------
STORE_MIB = 256  # [MiB] per-assembly arrays kept at most by default (~5e6 assemblies): above, the run streams
HIST_BINS = 2**16  # bins of a streamed metric's histogram: ~2e-5 of the range each, far below the
# sampling error of any percentile (p99 of 5e7 assemblies is known to ~1e-4 of its value)
HIST_PAD = 1.0  # the histogram spans the pilot's range widened by this many pilot spans on each side
PILOT_SAMPLES = 16 * BLOCK  # assemblies 0 .. 4095 set the histogram range (p99.98 of the pilot: its max)


def _metric_table(part: dict) -> np.ndarray:
    """One chunk's metrics as columns ``(n, 4 + n_orders)``: METRICS, then the order amplitudes."""
    return np.column_stack([part[m] for m in METRICS] + [part["orders"]])


class StreamStats:
    """Mergeable accumulators of the per-assembly metrics (columns of :func:`_metric_table`).

    Exact: count, mean and variance (each block of :data:`BLOCK` assemblies reduced on its own,
    blocks merged in order by Chan, Golub & LeVeque 1979, so the result does not depend on how
    blocks are grouped into chunks or on which worker computed them), min, max, the yield count
    for ``spec_rad`` and the jam count. Percentiles come from a histogram of :data:`HIST_BINS`
    fixed bins on ``[lo, lo + bins * width)`` plus an underflow and an overflow count: a
    percentile (and its bootstrap interval) is known within one bin width as long as its rank
    falls inside the bins (:meth:`unresolved`).
    """

    def __init__(self, lo, width, spec_rad=None, jam=False, bins=HIST_BINS):
        self.lo, self.width = np.asarray(lo, dtype=float), np.asarray(width, dtype=float)
        self.bins = int(bins)
        m = self.lo.size
        self.n = 0
        self.mean, self.m2 = np.zeros(m), np.zeros(m)
        self.min, self.max = np.full(m, np.inf), np.full(m, -np.inf)
        self.counts = np.zeros((m, self.bins + 2), dtype=np.int64)  # [underflow, bins..., overflow]
        self.spec_rad = spec_rad
        self.within = 0
        self.jam = 0 if jam else None
        self.next_start = 0

    @classmethod
    def from_pilot(cls, values, nonnegative, **kw) -> "StreamStats":
        """Histogram ranges from a pilot sample ``(n, m)``: its range widened by :data:`HIST_PAD` spans.

        A metric that cannot be negative starts at 0 at the lowest; a pilot with no spread gets a
        range of 1e-6 of its value (or 1e-15 rad) so that the bins have a positive width.
        """
        pmin, pmax = values.min(axis=0), values.max(axis=0)
        span = pmax - pmin
        pad = np.where(span > 0, HIST_PAD * span, np.maximum(np.abs(pmax) * 1e-6, 1e-15))
        lo = pmin - pad
        lo = np.where(nonnegative, np.maximum(lo, 0.0), lo)
        bins = kw.get("bins", HIST_BINS)
        return cls(lo, (pmax + pad - lo) / bins, **kw)

    @classmethod
    def from_range(cls, vmin, vmax, **kw) -> "StreamStats":
        """Bins spanning exactly ``[vmin, vmax]`` (the second pass, when the first one overflowed)."""
        bins = kw.get("bins", HIST_BINS)
        span = np.where(vmax > vmin, vmax - vmin, np.maximum(np.abs(vmax) * 1e-6, 1e-15))
        return cls(vmin, span * (1.0 + 1e-9) / bins, **kw)  # the 1e-9 keeps vmax in the last bin

    def add(self, start: int, part: dict) -> None:
        """Merge the metrics of assemblies ``start ..`` (whole blocks; chunks must come in order)."""
        if start != self.next_start:
            raise ValueError(f"start={start}: chunks must be merged in order (expected {self.next_start})")
        v = _metric_table(part)
        n, m = v.shape
        self.next_start += n
        # histogram: one bincount over every column (integer counts: order does not matter)
        idx = np.floor((v - self.lo) / self.width)
        idx = np.clip(idx, -1, self.bins).astype(np.int64) + 1 + np.arange(m) * (self.bins + 2)
        self.counts += np.bincount(idx.ravel(), minlength=m * (self.bins + 2)).reshape(m, -1)
        np.minimum(self.min, v.min(axis=0), out=self.min)
        np.maximum(self.max, v.max(axis=0), out=self.max)
        if self.spec_rad is not None:
            self.within += int(np.count_nonzero(part["peak_to_peak"] <= self.spec_rad))
        if self.jam is not None:
            self.jam += int(np.count_nonzero(part["jam"]))
        # moments: each block alone, then merged block after block
        full = n // BLOCK
        groups = [v[: full * BLOCK].reshape(full, BLOCK, m)] if full else []
        if n > full * BLOCK:
            groups.append(v[full * BLOCK :][None])
        for g in groups:
            cnt = g.shape[1]
            mean_b = g.sum(axis=1) / cnt
            dev = g - mean_b[:, None, :]
            m2_b = np.einsum("bij,bij->bj", dev, dev)
            for mb, qb in zip(mean_b, m2_b):
                if self.n == 0:
                    self.mean, self.m2 = mb.copy(), qb.copy()
                else:
                    tot = self.n + cnt
                    delta = mb - self.mean
                    self.mean = self.mean + delta * (cnt / tot)
                    self.m2 = self.m2 + qb + delta * delta * (self.n * cnt / tot)
                self.n += cnt

    # --- reading the histogram ---------------------------------------------------------------
    def value_at_rank(self, j: int, rank: int) -> float | None:
        """The ``rank``-th smallest value (1-based) of column ``j``, to within one bin width.

        Interpolated in its bin as if the bin's values were evenly spread (midpoint rule); ``None``
        when the rank falls in the underflow or overflow count.
        """
        c = self.counts[j]
        if rank <= c[0] or rank > self.n - c[-1]:
            return None
        cum = np.cumsum(c[1:-1]) + c[0]
        b = int(np.searchsorted(cum, rank))  # first bin whose cumulative count reaches the rank
        before = cum[b] - c[1 + b]
        return float(self.lo[j] + (b + (rank - before - 0.5) / c[1 + b]) * self.width[j])

    def unresolved(self, confidence: float = DEFAULT_CONFIDENCE) -> list:
        """``(column, percentile name)`` whose rank or interval ranks fall outside the bins."""
        bad = []
        for j in range(self.lo.size):
            for q, name in QUANTILES:
                if any(self.value_at_rank(j, r) is None for r in _bootstrap_ranks(self.n, q, confidence)):
                    bad.append((j, name))
        return bad

    def distribution_summary(self, j: int, confidence: float, scale: float = 1.0) -> dict:
        """The keys of :func:`distribution_summary` for column ``j`` (times ``scale``), and the resolution."""
        _check_confidence(confidence)
        n = self.n
        std = math.sqrt(self.m2[j] / (n - 1)) if n > 1 else 0.0
        out = _mean_part(n, float(self.mean[j]) * scale, std * scale, confidence)
        out.update(min=float(self.min[j]) * scale, max=float(self.max[j]) * scale)
        for q, name in QUANTILES:
            k, lo, hi = _bootstrap_ranks(n, q, confidence)
            vals = [self.value_at_rank(j, r) for r in (k, lo, hi)]
            if any(v is None for v in vals):
                raise ConfigError(f"confidence={confidence:g}: the {name} interval of this streamed run reaches "
                                  f"beyond its histogram range; use confidence=0.95 or store the values")
            out[name] = vals[0] * scale
            out[f"{name}_ci"] = [vals[1] * scale, vals[2] * scale]
        out["percentile_resolution"] = float(self.width[j]) * scale
        return out

    def coarse_histogram(self, j: int, bins: int) -> tuple[np.ndarray, np.ndarray]:
        """``(counts, edges)`` of column ``j`` over its occupied bins, merged into about ``bins`` bins."""
        inner = self.counts[j, 1:-1]
        used = np.flatnonzero(inner)
        a, b = (int(used[0]), int(used[-1]) + 1) if used.size else (0, 1)
        step = max(1, -(-(b - a) // bins))
        b = a + step * (-(-(b - a) // step))
        padded = np.zeros(b - a, dtype=np.int64)
        seg = inner[a : min(b, inner.size)]
        padded[: seg.size] = seg
        counts = padded.reshape(-1, step).sum(axis=1)
        edges = self.lo[j] + self.width[j] * np.arange(a, b + 1, step)
        return counts, edges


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
    phi, full_rev = _grid(design, wg_angle, step_deg)
    if orders is None:
        orders = default_orders(design) if full_rev else ()
    errors = ErrorSet.from_vector(design, params, spec.wg_orders)
    if combine == "loaded":  # the TE the errors add, linearised about the loaded equilibrium (MODEL.md 9)
        from swingdrive.load.solver import linearised_loaded_te

        te, valid = linearised_loaded_te(design, errors, phi, model)
        return {**te_metrics(te, valid, phi / design.signed_ratio, tuple(orders)), "jam": None}
    res = transmission_error(design, errors, phi, model=model, combine=combine)
    out = te_metrics(res.te, res.valid, res.ring_angle, tuple(orders))
    out["jam"] = bool(res.jam.any()) if combine == "rigid" else None
    return out


# --- the Monte Carlo ---------------------------------------------------------------------------
def store_limit_default(n_orders: int, rigid: bool) -> int:
    """Assemblies whose per-assembly arrays fit :data:`STORE_MIB` (8 bytes per metric and order, 1 for jam)."""
    per_assembly = 8 * (len(METRICS) + n_orders) + (1 if rigid else 0)
    return int(STORE_MIB * 2**20 // per_assembly)


def monte_carlo(design, tolerances: ToleranceSpec | dict | None = None, *, samples: int = DEFAULT_SAMPLES,
                seed: int = 0, model: str = "linear", combine: str = "loaded", wg_angle=None,
                step_deg: float = DEFAULT_STEP_DEG, orders=None, chunk_mib: float = DEFAULT_CHUNK_MIB,
                progress: bool = False, scheduler=None, exact_check: int = 0, callback=None,
                spec_rad: float | None = None, csv=None, store_limit: int | None = None) -> ToleranceResult:
    """Distribution of TE metrics over ``samples`` assemblies built to ``tolerances``.

    Parameters
    ----------
    design : Design
    tolerances : ToleranceSpec or dict, optional
        A parsed spec or a raw ``[tolerances]`` table (default: the paper's 0.006 mm each).
    samples : int
        Number of assemblies (>= 1).
    seed : int
        Seed of the random streams (>= 0); equal seeds give equal assemblies.
    model : {"linear", "paper", "exact"}
        ``exact`` evaluates every assembly with the Newton solver: slow, for small samples.
    combine : {"loaded", "rigid"}
    wg_angle : array_like, optional
        WG angles [rad]; default one ring revolution at ``step_deg`` [deg].
    orders : sequence of int, optional
        Orders per ring revolution to report (default 1 and ``Zk``).
    chunk_mib : float
        Memory budget of one chunk's working arrays [MiB].
    progress : bool
        tqdm progress bar on stderr.
    scheduler : None, str or distributed.Client
        ``None`` runs in this process; an address or a client sends the chunks to a
        dask.distributed cluster (:mod:`swingdrive.analysis.distributed`). Same numbers either way.
    exact_check : int
        Re-evaluate the first ``exact_check`` assemblies with ``model="exact"`` and store the
        comparison in ``info["exact_check"]`` (first-order models only).
    callback : callable, optional
        ``callback(done, total)`` after every chunk (every assembly with ``exact``), in the calling
        thread. An exception it raises (e.g. :class:`Cancelled`) stops the run within about one
        chunk per worker and propagates.
    spec_rad : float, optional
        Peak-to-peak budget [rad]: the yield is counted during the run (a streamed run can report
        its yield for this budget only) and is the default of :meth:`ToleranceResult.summary`.
    csv : path, optional
        Write one row per assembly (:class:`CsvRows`) as the chunks arrive, in assembly order.
    store_limit : int, optional
        Keep per-assembly arrays up to this many samples (default :func:`store_limit_default`,
        :data:`STORE_MIB` of arrays). Above it the run *streams*: the result keeps mergeable
        accumulators (:class:`StreamStats`) instead, so memory stays bounded at any sample count;
        mean, std, min, max and the yield are exact, percentiles known within
        ``percentile_resolution``. The ``exact`` model always stores.
    """
    samples = _check_samples(samples)
    seed = _check_seed(seed)
    _choice("model", model, MODES)
    _choice("combine", combine, MC_COMBINES)
    exact_check = _check_samples(exact_check, "exact_check") if exact_check else 0
    if spec_rad is not None:
        spec_rad = _check_spec(spec_rad)
    if callback is not None and not callable(callback):
        raise ConfigError(f"callback={callback!r}: must be callable as callback(done, total)")
    if store_limit is not None:
        store_limit = _check_samples(store_limit, "store_limit")
    from swingdrive.analysis.distributed import check_scheduler

    scheduler = check_scheduler(scheduler)  # a malformed address fails now, not after the connection timeout
    spec = tolerance_spec_of(tolerances, design)
    phi, full_rev = _grid(design, wg_angle, step_deg)
    if model == "exact":
        res = _monte_carlo_direct(design, spec, samples, seed, model, combine, phi if not full_rev else None,
                                  step_deg, orders, progress, callback)
        res.info["spec_rad"] = spec_rad
        if csv is not None:
            res.write_csv(csv)
        return res
    evaluator = fast_evaluator(linear_te(design, None if full_rev else phi, model=model, combine=combine,
                                         orders=orders, wg_orders=spec.wg_orders, step_deg=step_deg), spec)
    size = chunk_size(evaluator, chunk_mib)
    no = len(evaluator.orders)
    rigid = combine == "rigid"
    limit = store_limit_default(no, rigid) if store_limit is None else store_limit
    info = {"chunk_size": size, "step_deg": step_deg if full_rev else None, "store_limit": limit,
            "spec_rad": spec_rad}
    run = _ChunkRunner(evaluator, spec, seed, size, scheduler, samples, progress, callback)
    with run, (CsvRows(csv, evaluator.orders, rigid) if csv is not None else _NoRows()) as rows:
        if samples <= limit:
            m = {k: np.empty(samples) for k in METRICS}
            m["orders"] = np.empty((samples, no))
            m["jam"] = np.empty(samples, dtype=bool) if rigid else None

            def store(a, b, part):  # fill the result arrays as chunks arrive: results are never held twice
                for key, arr in m.items():
                    if arr is not None:
                        arr[a:b] = part[key]
                rows.write(a, part)

            run.chunks(0, samples, store)
            acc = None
        else:
            acc = _stream(run, samples, spec_rad, rigid, rows)
            m = dict.fromkeys(METRICS + ("orders", "jam"))
            info["histogram_passes"] = run.passes
    info["chunks"] = run.count
    result = ToleranceResult(model, combine, samples, seed, evaluator.orders, m["peak_to_peak"], m["max_abs"],
                             m["rms"], m["mean"], m["orders"], m["jam"], spec, info, acc)
    if exact_check:
        fast = None if acc is None else evaluate_chunk(evaluator, spec, seed, 0, min(exact_check, samples))
        result.info["exact_check"] = exact_comparison(design, spec, result, exact_check,
                                                      wg_angle=None if full_rev else phi, step_deg=step_deg, fast=fast)
    return result


def _stream(run, samples, spec_rad, rigid, rows) -> StreamStats:
    """A streamed run: pilot, histogram ranges, the rest; a second pass if a percentile overflowed."""
    kw = dict(spec_rad=spec_rad, jam=rigid)
    pilot_stop = min(samples, PILOT_SAMPLES)
    pilot = []
    run.chunks(0, pilot_stop, lambda a, b, part: (pilot.append((a, part)), rows.write(a, part)))
    values = np.concatenate([_metric_table(p) for _, p in pilot])
    nonnegative = np.arange(values.shape[1]) != METRICS.index("mean")  # every metric but the mean is >= 0
    acc = StreamStats.from_pilot(values, nonnegative, **kw)
    for a, part in pilot:
        acc.add(a, part)
    pilot = values = None  # free the pilot rows before the main pass
    run.chunks(pilot_stop, samples, lambda a, b, part: (acc.add(a, part), rows.write(a, part)))
    if not acc.unresolved():
        return acc
    # a percentile or its interval lies beyond the pilot's range: bin the same assemblies again over
    # their exact [min, max] (deterministic: min and max do not depend on the chunking)
    again = StreamStats.from_range(acc.min, acc.max, **kw)
    run.restart()
    run.chunks(0, samples, lambda a, b, part: again.add(a, part))
    return again


class _NoRows:
    def __enter__(self):
        return self

    def write(self, start, part):
        pass

    def __exit__(self, *exc):
        return False


class _ChunkRunner:
    """Runs assembly ranges in chunks (:func:`~swingdrive.analysis.distributed.map_chunks`) and hands
    each chunk to a consumer in assembly order, counting progress for the bar and the callback."""

    def __init__(self, evaluator, spec, seed, size, scheduler, samples, progress, callback):
        self.evaluator, self.spec, self.seed, self.size, self.scheduler = evaluator, spec, seed, size, scheduler
        self.total, self.done, self.count, self.passes = samples, 0, 0, 1
        self.samples = samples
        self.callback = callback
        self.bar = _progress_bar(samples, progress, "Monte Carlo")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.bar.close()
        return False

    def restart(self):
        """A second pass over every assembly: progress goes on to twice the sample count."""
        self.passes += 1
        self.total += self.samples
        self.bar.total = self.total
        self.bar.refresh()

    def chunks(self, start, stop, consume):
        from swingdrive.analysis.distributed import map_chunks

        bounds = [(s, min(s + self.size, stop)) for s in range(start, stop, self.size)]
        self.count += len(bounds)
        waiting, nxt = {}, [0]

        def on_result(k, part):
            waiting[k] = part  # chunks may finish out of order; they are consumed in order
            while nxt[0] in waiting:
                a, b = bounds[nxt[0]]
                consume(a, b, waiting.pop(nxt[0]))
                nxt[0] += 1
            n = bounds[k][1] - bounds[k][0]
            self.done += n
            self.bar.update(n)
            if self.callback is not None:
                self.callback(self.done, self.total)

        map_chunks(self.evaluator, self.spec, self.seed, bounds, scheduler=self.scheduler, on_result=on_result)


def _progress_bar(total, enabled, desc):
    from tqdm import tqdm

    return tqdm(total=total, disable=not enabled, file=sys.stderr, unit="asm", desc=desc, leave=False)


def _monte_carlo_direct(design, spec, samples, seed, model, combine, wg_angle, step_deg, orders, progress,
                        callback=None):
    phi, full_rev = _grid(design, wg_angle, step_deg)
    if orders is None:
        orders = default_orders(design) if full_rev else ()
    orders = _check_orders(orders, phi.size)  # the same rule as the fast path, before any work
    scale = spec.scale()
    z = draw_assemblies(spec, seed, 0, samples) * scale
    rows = []
    with _progress_bar(samples, progress, f"{model} TE") as bar:
        for i in range(samples):
            rows.append(direct_metrics(design, spec, z[i], model=model, combine=combine, wg_angle=wg_angle,
                                       step_deg=step_deg, orders=orders))
            bar.update(1)
            if callback is not None:
                callback(i + 1, samples)
    get = lambda k: np.array([r[k] for r in rows])  # noqa: E731
    jam = get("jam").astype(bool) if combine == "rigid" else None
    return ToleranceResult(model, combine, samples, seed, orders, get("peak_to_peak"), get("max_abs"), get("rms"),
                           get("mean"), np.stack([r["orders"] for r in rows]), jam, spec, {"step_deg": step_deg})


def exact_comparison(design, spec, result: ToleranceResult, count: int, *, wg_angle=None,
                     step_deg=DEFAULT_STEP_DEG, fast: dict | None = None) -> dict:
    """Evaluate the first ``count`` assemblies of ``result`` with the exact model and compare.

    Returns the exact and fast peak-to-peak values [rad] and the largest differences, absolute
    [rad] and relative to the fast peak-to-peak. The first-order models differ from the exact one
    by terms of second order in the errors (MODEL.md sect. 6), so for micrometre tolerances the
    relative difference should be of the order of the tolerance over the drive's dimensions.
    ``fast``: the fast metrics of those assemblies when ``result`` is streamed (no arrays).
    """
    count = min(_check_samples(count, "exact_check"), result.samples)
    z = draw_assemblies(spec, result.seed, 0, count) * spec.scale()
    exact = [direct_metrics(design, spec, z[i], model="exact", combine=result.combine, wg_angle=wg_angle,
                            step_deg=step_deg, orders=()) for i in range(count)]
    ex_p2p = np.array([e["peak_to_peak"] for e in exact])
    ex_max = np.array([e["max_abs"] for e in exact])
    if fast is None:
        fast_p2p, fast_max = result.peak_to_peak[:count], result.max_abs[:count]
    else:
        fast_p2p, fast_max = fast["peak_to_peak"][:count], fast["max_abs"][:count]
    d = np.abs(ex_p2p - fast_p2p)
    return {
        "samples": count,
        "model": result.model,
        "exact_peak_to_peak_rad": ex_p2p,
        "fast_peak_to_peak_rad": fast_p2p,
        "max_abs_diff_peak_to_peak_deg": float(np.degrees(d.max())),
        "max_rel_diff_peak_to_peak": float((d / fast_p2p).max()),
        "max_abs_diff_max_abs_deg": float(np.degrees(np.abs(ex_max - fast_max).max())),
    }
