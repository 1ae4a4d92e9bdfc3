"""Tolerances as random parts: the :class:`ToleranceSpec`, its draw laws and the reproducible random streams.

The first stage of the tolerance Monte Carlo (:mod:`swingdrive.analysis.tolerance`): a parsed
``[tolerances]`` table laid onto the TE parameter vector of one design
(:meth:`swingdrive.te.errors.ErrorSet.to_vector`), and the assemblies drawn from it.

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

Reproducibility
---------------
Assemblies are drawn in blocks of :data:`BLOCK`; block ``b`` draws from its own PCG64 stream
seeded by ``SeedSequence(seed, spawn_key=(b,))`` (the ``b``-th child of ``SeedSequence(seed)``).
Assembly ``i`` is therefore the same drive whatever the chunk size, the scheduler or the number
of workers, and the allocation optimiser sees the same assemblies at every trial tolerance
(common random numbers: draws are made at unit tolerance and scaled).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from swingdrive.exceptions import ConfigError
from swingdrive.te.errors import ERROR_KEYS, PAPER_ERROR_MM
from swingdrive.te.layout import ERROR_TYPES, layout_of
from swingdrive.validation import require_number

DISTRIBUTIONS = ("normal", "uniform")
NORMAL_SIGMAS = 3.0  # a tolerance is +-3 sigma of a normal process: Cp = 1, 99.73 % of parts inside
BLOCK = 256  # assemblies per random stream: the unit of reproducibility (chunks are whole blocks)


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
        """Number of independent draws of the item: one per column (scalar) or per row (polar)."""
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
        """The tolerance entries and cost factors, as plain values (for ``--json`` and reports).

        Returns
        -------
        dict
            ``{"entries": {name: {"tolerance_mm" [mm], "distribution", "count"}}, "costs": {group: c_k}}``,
            ``count`` being :attr:`ToleranceItem.n_draws` and ``c_k`` the group's cost factor [-].
        """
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
    lay = layout_of(design)
    t, law = PAPER_ERROR_MM, "normal"
    items = tuple(  # every block the shorthand {tolerance = t} of its type covers (the WG constant, not its harmonics)
        ToleranceItem(et.key, et.key if len(et.blocks) == 1 else f"{et.key}.{b.part}",
                      "disc" if et.kind == "polar" else law, b.vector, t, lay.columns(b.name))
        for et in ERROR_TYPES for b in et.blocks if b.shorthand)
    return ToleranceSpec(items, lay.count, (), {key: 1.0 for key in ERROR_KEYS})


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
    count = layout_of(design, tolerances.wg_orders).count
    if tolerances.n_params != count:
        raise ConfigError(f"tolerances: made for a parameter vector of {tolerances.n_params}, this design has "
                          f"{count}: parse them for this design")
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


# --- random streams -------------------------------------------------------------------------------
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
