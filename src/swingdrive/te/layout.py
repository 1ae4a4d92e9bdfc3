"""The parameter vector of the component errors (Wei 2020, sect. 3): its one definition.

Every error enters the first-order models linearly (MODEL.md sect. 6), so an error set is a vector
of parameters [mm]: the basis of the influence matrices, the fast tolerance analysis, the Sobol
indices, the allocation and the identification from rig data. :data:`ERROR_TYPES` says, once,
what each error type is: its ``[errors]``/``[tolerances]`` key (also its group name), its labels,
the :class:`~swingdrive.te.errors.ErrorSet` field(s) it fills and its parameter *blocks*, each with
a size rule:

=============  ==========================================  ================================
size rule      items                                       index in the names
=============  ==========================================  ================================
``one``        1 (a value of the whole drive)              none: ``ring_form``
``rods``       ``Zb``, one per swing rod ``j``             ``rod_length[j]``
``spaces``     ``Zk``, one per ring tooth space ``k``      ``ring_radial[k]``
``wg_orders``  one per WG profile harmonic order ``n``     ``wg_profile_cos[n]``
=============  ==========================================  ================================

A block is a scalar per item or a 2-vector per item (components ``x``/``y`` of an eccentricity,
``cos``/``sin`` of a harmonic). The 2-vector blocks of many items store all ``x`` then all ``y``
(``rod_ecc_x[0..Zb-1]``, ``rod_ecc_y[..]``), except where ``interleaved`` (the harmonics:
``cos[n], sin[n]`` per order). The types are in the vector's order; within a type, its blocks.

:class:`ParameterLayout` lays the blocks out for one design and set of WG harmonic orders: the
names, groups, units and count of the parameters, the slice and the columns of each block and
group, and the packing of block values into the vector and back. Adding an error type is one
entry of :data:`ERROR_TYPES` (plus the field of :class:`~swingdrive.te.errors.ErrorSet` and its
physics, see ``docs/architecture.md``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from swingdrive.exceptions import ConfigError
from swingdrive.validation import is_integer

SIZE_RULES = ("one", "rods", "spaces", "wg_orders")
KINDS = ("polar", "scalar")  # polar: a position of random direction (x/y), toleranced as a disc
XY = ("x", "y")
COS_SIN = ("cos", "sin")

# The one field that is a function, not an array: the WG profile deviation w_H(psi) [mm]
# (:class:`~swingdrive.te.errors.WGProfileError`), evaluated at the WG body angle psi of the contact.
# Its blocks are the constant and the cos/sin coefficients of each harmonic order.
PROFILE_FIELD = "wg_profile"


@dataclass(frozen=True)
class Block:
    """One family of parameters of an error type (module docstring).

    Attributes
    ----------
    name : str
        Base name of its parameters (``rod_ecc`` gives ``rod_ecc_x[j]``, ``rod_ecc_y[j]``).
    field : str
        The :class:`~swingdrive.te.errors.ErrorSet` field it reads and writes (and the
        :class:`~swingdrive.te.first_order.Coefficients` field of its influence coefficient).
    size : str
        Size rule, one of :data:`SIZE_RULES`.
    components : tuple of str
        ``()`` for a scalar per item, two names for a 2-vector per item.
    interleaved : bool
        2-vector blocks: item by item (``cos[n], sin[n], ...``) instead of all first components first.
    part : str or None
        Sub-key of a type with several blocks in ``[errors]`` and ``[tolerances]`` (``form``).
    shorthand : bool
        A ``[tolerances]`` entry ``{tolerance = t}`` of the type covers this block.
    """

    name: str
    field: str
    size: str
    components: tuple = ()
    interleaved: bool = False
    part: str | None = None
    shorthand: bool = True

    @property
    def vector(self) -> bool:
        """True for a 2-vector per item."""
        return bool(self.components)


@dataclass(frozen=True)
class ErrorType:
    """One of the component errors (Wei 2020, sect. 3) and its parameter blocks.

    Attributes
    ----------
    key : str
        ``[errors]`` / ``[tolerances]`` key and the name of its group.
    label : str
        Label of the paper's figure for plots and tables.
    name : str
        Plain name for reports.
    figure : str or None
        Panel of Wei 2020, Fig. 6 (``"6b"``): the order of the paper's study; None if not studied.
    kind : str
        ``polar``: a position (x/y offset of random direction, a disc tolerance); ``scalar``.
    blocks : tuple of Block
    unit : str
        Unit of its parameters.
    """

    key: str
    label: str
    name: str
    figure: str | None
    kind: str
    blocks: tuple
    unit: str = "mm"

    @property
    def fields(self) -> tuple:
        """The ErrorSet fields of this type, in block order."""
        return tuple(dict.fromkeys(b.field for b in self.blocks))

    @property
    def parts(self) -> tuple:
        """Sub-keys of a type with several blocks (``()`` for one block)."""
        return tuple(b.part for b in self.blocks if b.part is not None)


ERROR_TYPES = (
    ErrorType("wg_eccentricity", "WG eccentric error (Fig. 6b)", "Wave-generator eccentricity", "6b", "polar",
              (Block("wg_ecc", "wg_ecc", "one", XY),)),  # Wei 2020, eq. (2)
    ErrorType("wg_profile", "WG tooth profile error (Fig. 6a)", "Wave-generator profile error", "6a", "scalar",
              (Block("wg_profile_const", PROFILE_FIELD, "one", part="constant"),
               Block("wg_profile", PROFILE_FIELD, "wg_orders", COS_SIN, interleaved=True, part="harmonics",
                     shorthand=False))),
    ErrorType("rod_eccentricity", "swing-rod eccentric error (Fig. 6c)", "Swing-rod pivot eccentricity", "6c", "polar",
              (Block("rod_ecc", "rod_ecc", "rods", XY),)),  # Wei 2020, eq. (5)
    ErrorType("rod_length", "swing-rod length error (Fig. 6d)", "Swing-rod length error", "6d", "scalar",
              (Block("rod_length", "rod_length", "rods"),)),  # Wei 2020, eq. (7)
    ErrorType("ring_eccentricity", "ring gear eccentric error (Fig. 6e)", "Ring eccentricity", "6e", "polar",
              (Block("ring_ecc", "ring_ecc", "one", XY),)),  # Wei 2020, eq. (17)
    ErrorType("ring_profile", "ring gear tooth profile error (Fig. 6f)", "Ring tooth profile error", "6f", "scalar",
              (Block("ring_form", "ring_form", "one", part="form"),  # Wei 2020, eq. (15)
               Block("ring_radial", "ring_radial", "spaces", part="radial"),  # Wei 2020, eq. (13)
               Block("ring_pitch", "ring_pitch", "spaces", part="pitch"))),  # Wei 2020, eq. (14)
)

ERROR_TYPE = {t.key: t for t in ERROR_TYPES}
ERROR_KEYS = tuple(t.key for t in ERROR_TYPES)  # the vector's and the config's order
# the paper's order (Wei 2020, Fig. 6a-f), then any type the paper does not study
PAPER_ORDER = tuple(t.key for t in sorted(ERROR_TYPES, key=lambda t: (t.figure is None, t.figure or "")))
ERROR_FIELDS = tuple(dict.fromkeys(f for t in ERROR_TYPES for f in t.fields))  # the ErrorSet fields, in order
BLOCKS = tuple(b for t in ERROR_TYPES for b in t.blocks)
BLOCK = {b.name: b for b in BLOCKS}
GROUP_OF_BLOCK = {b.name: t.key for t in ERROR_TYPES for b in t.blocks}


def _check_registry():
    keys, names, fields = set(), set(), set()
    for t in ERROR_TYPES:
        assert t.key not in keys and t.kind in KINDS and t.blocks, t.key
        keys.add(t.key)
        assert len(t.blocks) == 1 or len(t.parts) == len(t.blocks), f"{t.key}: every block of several needs a part"
        assert t.kind != "polar" or (len(t.blocks) == 1 and t.blocks[0].components == XY), t.key
        for b in t.blocks:
            assert b.size in SIZE_RULES and len(b.components) in (0, 2) and b.name not in names, b.name
            names.add(b.name)
        for f in t.fields:
            assert f not in fields, f"{f}: one field belongs to one type"
            fields.add(f)
            assert f == PROFILE_FIELD or sum(b.field == f for b in t.blocks) == 1, f"{f}: an array field has one block"


_check_registry()


def field_rule(name: str) -> tuple[str, bool]:
    """How the field ``name`` acts on tooth ``j`` in contact with ring space ``k``: its size rule (``"psi"``
    for the WG profile, a function of the WG body angle) and whether it is a 2-vector."""
    if name == PROFILE_FIELD:
        return "psi", False
    b = next(b for b in BLOCKS if b.field == name)
    return b.size, b.vector


def check_wg_orders(wg_orders) -> tuple:
    """``wg_orders`` as a tuple of distinct positive integers (the WG harmonic orders of the vector)."""
    out = []
    for o in tuple(wg_orders):
        if not is_integer(o) or o < 1:
            raise ConfigError(f"wg_orders: harmonic order {o!r} must be a positive integer")
        if int(o) in out:
            raise ConfigError(f"wg_orders: harmonic order {int(o)} given twice")
        out.append(int(o))
    return tuple(out)


@dataclass(frozen=True)
class ParameterLayout:
    """The parameter vector of one design and set of WG harmonic orders (module docstring).

    Parameters
    ----------
    design : Design
        Anything with ``movable_teeth`` (``Zb``) and ``ring_teeth`` (``Zk``).
    wg_orders : sequence of int
        WG profile harmonic orders carried in the vector (default none).
    """

    design: object
    wg_orders: tuple = ()
    _slices: dict = field(init=False, repr=False, compare=False)
    _columns: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "wg_orders", check_wg_orders(self.wg_orders))
        slices, k = {}, 0
        for b in BLOCKS:
            n = self.items(b) * (2 if b.vector else 1)
            slices[b.name] = slice(k, k + n)
            k += n
        object.__setattr__(self, "_slices", slices)
        object.__setattr__(self, "_columns", {b.name: self._block_columns(b) for b in BLOCKS})

    # --- sizes -----------------------------------------------------------------------------------
    def items(self, block: Block) -> int:
        """Number of items of ``block`` (1, ``Zb``, ``Zk`` or the number of WG orders)."""
        return {"one": 1, "rods": self.design.movable_teeth, "spaces": self.design.ring_teeth,
                "wg_orders": len(self.wg_orders)}[block.size]

    def indices(self, block: Block) -> tuple:
        """Index of each item in the names: none for ``one``, ``j``, ``k`` or the order ``n``."""
        return (None,) if block.size == "one" else tuple(self.wg_orders) if block.size == "wg_orders" \
            else tuple(range(self.items(block)))

    def shape(self, block: Block) -> tuple:
        """Shape of the block's value: ``()``/``(2,)`` for ``one``, else ``(items,)``/``(items, 2)``."""
        head = () if block.size == "one" else (self.items(block),)
        return head + ((2,) if block.vector else ())

    @property
    def count(self) -> int:
        """Length of the parameter vector."""
        return max((s.stop for s in self._slices.values()), default=0)

    # --- names, groups, units ----------------------------------------------------------------------
    @functools.cached_property
    def names(self) -> list:
        """Name of every parameter, e.g. ``wg_ecc_x``, ``rod_ecc_y[3]``, ``wg_profile_cos[2]``, ``ring_pitch[0]``."""
        out = [None] * self.count
        for b in BLOCKS:
            cols = self.columns(b.name)
            for i, idx in enumerate(self.indices(b)):
                tail = "" if idx is None else f"[{idx}]"
                if b.vector:
                    for c, comp in enumerate(b.components):
                        out[cols[i, c]] = f"{b.name}_{comp}{tail}"
                else:
                    out[cols[i]] = f"{b.name}{tail}"
        return out

    @property
    def groups(self) -> list:
        """Error group (the :data:`ERROR_TYPES` key) of every parameter."""
        out = [None] * self.count
        for b in BLOCKS:
            for c in self.columns(b.name).ravel():
                out[c] = GROUP_OF_BLOCK[b.name]
        return out

    @property
    def units(self) -> list:
        """Unit of every parameter."""
        out = [None] * self.count
        for t in ERROR_TYPES:
            for c in self.group_columns(t.key):
                out[c] = t.unit
        return out

    # --- where the blocks are ----------------------------------------------------------------------
    def slice(self, block: str) -> slice:
        """The slice of the vector that block ``block`` (its :attr:`Block.name`) fills."""
        if block not in self._slices:
            raise ConfigError(f"block={block!r}: unknown, choose one of {', '.join(self._slices)}")
        return self._slices[block]

    def columns(self, block: str) -> np.ndarray:
        """Column of every parameter of ``block``: shape ``(items,)``, or ``(items, 2)`` for a 2-vector block."""
        self.slice(block)  # names an unknown block
        return self._columns[block].copy()

    def _block_columns(self, b: Block) -> np.ndarray:
        sl = self._slices[b.name]
        idx = np.arange(sl.start, sl.stop)
        if not b.vector:
            return idx
        n = self.items(b)
        return idx.reshape(n, 2) if b.interleaved else np.ascontiguousarray(idx.reshape(2, n).T)

    def group_columns(self, group: str) -> np.ndarray:
        """Every column of error group ``group`` (an :data:`ERROR_TYPES` key), ascending."""
        if group not in ERROR_TYPE:
            raise ConfigError(f"group={group!r}: unknown, choose one of {', '.join(ERROR_KEYS)}")
        return np.concatenate([np.arange(self.slice(b.name).start, self.slice(b.name).stop)
                               for b in ERROR_TYPE[group].blocks])

    def positions(self) -> list:
        """``(name, x column, y column)`` of every position (eccentricity, a ``polar`` type's 2-vector):
        ``("wg_ecc", 0, 1)``, ``("rod_ecc[3]", ..)``."""
        out = []
        for t in ERROR_TYPES:
            if t.kind != "polar":
                continue
            for b in t.blocks:
                cols = self.columns(b.name)
                for i, idx in enumerate(self.indices(b)):
                    out.append((b.name + ("" if idx is None else f"[{idx}]"), int(cols[i, 0]), int(cols[i, 1])))
        return out

    # --- values -----------------------------------------------------------------------------------
    def pack(self, values: dict) -> np.ndarray:
        """The parameter vector [mm] from each block's value (:meth:`shape`), keyed by block name."""
        vec = np.zeros(self.count)
        for b in BLOCKS:
            v = np.asarray(values[b.name], dtype=float)
            if v.shape != self.shape(b):
                raise ConfigError(f"{b.field}: shape {v.shape}, expected {self.shape(b)} for this design")
            vec[self._columns[b.name]] = v.reshape(-1, 2) if b.vector else v.reshape(-1)
        return vec

    def unpack(self, vec) -> dict:
        """Each block's value (a fresh array of :meth:`shape`) from the parameter vector ``vec`` [mm]."""
        vec = np.asarray(vec, dtype=float)
        if vec.shape != (self.count,):
            raise ConfigError(f"parameter vector has shape {vec.shape}, expected ({self.count},)")
        return {b.name: vec[self._columns[b.name]].reshape(self.shape(b)) for b in BLOCKS}


@functools.lru_cache(maxsize=128)
def _layout(design, wg_orders: tuple) -> ParameterLayout:
    return ParameterLayout(design, wg_orders)


def layout_of(design, wg_orders=()) -> ParameterLayout:
    """The :class:`ParameterLayout` of ``design`` (cached: a Design is frozen and hashable)."""
    try:
        return _layout(design, tuple(wg_orders))
    except TypeError:  # an unhashable stand-in for a design
        return ParameterLayout(design, wg_orders)
