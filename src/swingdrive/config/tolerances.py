"""The ``[tolerances]`` table (mm) into a :class:`~swingdrive.analysis.tolerance.ToleranceSpec`.

What a tolerance means (normal three-sigma band, uniform band, position tolerance drawn over a
disc) is stated in :mod:`swingdrive.analysis.tolerance`; this module checks the table and maps each
entry onto the columns of the design's parameter vector (:class:`swingdrive.te.layout.ParameterLayout`).
The entries follow the registry :data:`swingdrive.te.layout.ERROR_TYPES`: a ``polar`` type (an
eccentricity) is one position tolerance, a type of one scalar block one tolerance with its
distribution, a type of several blocks one entry per part (``form``, ``radial``...) or the shorthand
``tolerance`` for the parts it covers; a per-order block (the WG harmonics) a list of ``{order, ...}``.
"""

from __future__ import annotations

from swingdrive.analysis.tolerance_spec import DISTRIBUTIONS, ToleranceItem, ToleranceSpec, default_tolerance_spec
from swingdrive.exceptions import ConfigError
from swingdrive.te.errors import PAPER_ERROR_MM
from swingdrive.te.layout import ERROR_KEYS, ERROR_TYPES, layout_of
from swingdrive.validation import as_table, check_keys, harmonic_entries, require_number

DEFAULT_TOLERANCE_MM = PAPER_ERROR_MM  # the paper's study condition (Wei 2020, sect. 5): 0.006 mm each


DEFAULT_DISTRIBUTION = "normal"


DEFAULT_COST = 1.0  # cost factor c_k [cost unit x mm]: all errors equally expensive unless told


_ENTRY_KEYS_SCALAR = ("tolerance", "distribution", "cost")


_ENTRY_KEYS_ECC = ("tolerance", "cost")


# --- parsing [tolerances] -----------------------------------------------------------------------
def _tolerance_value(table, where):
    if "tolerance" not in table:
        raise ConfigError(f"{where}: missing 'tolerance' [mm]")
    return require_number(table["tolerance"], f"{where}.tolerance", unit="mm", allow_negative=False)


def _distribution(table, where):
    law = table.get("distribution", DEFAULT_DISTRIBUTION)
    if law not in DISTRIBUTIONS:
        raise ConfigError(f"{where}.distribution={law!r}: choose one of {', '.join(DISTRIBUTIONS)}")
    return law


def _cost(table, where):
    if "cost" not in table:
        return DEFAULT_COST
    c = require_number(table["cost"], f"{where}.cost", allow_negative=False)
    if c <= 0:
        raise ConfigError(f"{where}.cost={c:g}: must be positive (the cost model is c / t)")
    return c


def default_tolerance_table() -> dict:
    """The paper's study condition (Wei 2020, sect. 5) as a ``[tolerances]`` table: 0.006 mm each."""
    t = DEFAULT_TOLERANCE_MM
    return {et.key: {"tolerance": t} if et.kind == "polar" else {"tolerance": t, "distribution": DEFAULT_DISTRIBUTION}
            for et in ERROR_TYPES}


def _table_wg_orders(table) -> tuple:
    """The WG harmonic orders a ``[tolerances]`` table names: they lay out the parameter vector."""
    wg_orders: list[int] = []
    for et in ERROR_TYPES:
        for b in et.blocks:
            entry = table.get(et.key)
            if b.size != "wg_orders" or not isinstance(entry, dict):
                continue
            for hw, _, order in harmonic_entries(entry.get(b.part, []), f"[tolerances].{et.key}.{b.part}"):
                if order in wg_orders:
                    raise ConfigError(f"{hw}.order={order}: given twice; one entry per harmonic order")
                wg_orders.append(order)
    return tuple(wg_orders)


def _part_items(et, entry, where, lay) -> list:
    """The items of a type of several blocks: one per part given (or the shorthand's parts)."""
    parts = et.parts
    if "tolerance" in entry:  # shorthand: one tolerance for every part it covers
        check_keys(entry, _ENTRY_KEYS_SCALAR, where)
        sub = {k: entry[k] for k in ("tolerance", "distribution") if k in entry}
        entry = {b.part: sub for b in et.blocks if b.shorthand}
    else:
        check_keys(entry, parts + ("cost",), where)
        if not any(p in entry for p in parts):
            raise ConfigError(f"{where}: give 'tolerance' or at least one of {', '.join(parts)}")
    items = []
    for b in et.blocks:
        if b.part not in entry:
            continue
        pw, cols = f"{where}.{b.part}", lay.columns(b.name)
        if b.size == "wg_orders":  # a list of {order, tolerance, distribution}, one per harmonic order
            harmonics = entry[b.part] or []
            if not isinstance(harmonics, list):
                raise ConfigError(f"{pw}={harmonics!r}: must be a list of tables")
            for k, h in enumerate(harmonics):
                hw = f"{pw}[{k}]"
                check_keys(h, ("order", "tolerance", "distribution"), hw)
                i = lay.wg_orders.index(h["order"])
                items.append(ToleranceItem(et.key, f"{et.key}.{b.part}[{k}]", _distribution(h, hw), True,
                                           _tolerance_value(h, hw), cols[i : i + 1]))
        else:
            part = as_table(entry[b.part], pw)
            check_keys(part, ("tolerance", "distribution"), pw)
            items.append(ToleranceItem(et.key, f"{et.key}.{b.part}", _distribution(part, pw), b.vector,
                                       _tolerance_value(part, pw), cols))
    return items


def tolerances_from_table(table: dict | None, design) -> ToleranceSpec:
    """Parse a ``[tolerances]`` table (mm) into a :class:`ToleranceSpec` for ``design``.

    Entries (one per error of ``[errors]``)::

        wg_eccentricity   = {tolerance = 0.006, cost = 1.0}           # position tolerance (disc)
        rod_eccentricity  = {tolerance = 0.006}                       # each pivot independently
        ring_eccentricity = {tolerance = 0.006}
        rod_length        = {tolerance = 0.006, distribution = "normal"}   # each rod independently
        wg_profile        = {tolerance = 0.006}                       # the constant normal deviation
        wg_profile        = {constant = {tolerance = 0.004}, harmonics = [{order = 2, tolerance = 0.003,
                             distribution = "uniform"}], cost = 2.0}
        ring_profile      = {tolerance = 0.006}                       # form, radial and pitch alike
        ring_profile      = {form = {tolerance = 0.004}, radial = {tolerance = 0.006},
                             pitch = {tolerance = 0.008, distribution = "uniform"}}

    An empty or absent table gives the paper's tolerances (:func:`default_tolerance_table`,
    :func:`~swingdrive.analysis.tolerance.default_tolerance_spec`); an omitted entry of a
    non-empty table is exact.
    """
    table = dict(table or {})
    if not table:
        return default_tolerance_spec(design)
    check_keys(table, ERROR_KEYS, "[tolerances]")
    lay = layout_of(design, _table_wg_orders(table))
    items, costs = [], {}
    for et in ERROR_TYPES:
        if et.key not in table:
            continue
        where = f"[tolerances].{et.key}"
        entry = as_table(table[et.key], where)
        costs[et.key] = _cost(entry, where)
        if et.kind == "polar":  # a position tolerance: the offset lies in a disc
            check_keys(entry, _ENTRY_KEYS_ECC, where)
            t = _tolerance_value(entry, where)
            items.append(ToleranceItem(et.key, et.key, "disc", True, t, lay.columns(et.blocks[0].name)))
        elif len(et.blocks) == 1:
            check_keys(entry, _ENTRY_KEYS_SCALAR, where)
            b = et.blocks[0]
            items.append(ToleranceItem(et.key, et.key, _distribution(entry, where), b.vector,
                                       _tolerance_value(entry, where), lay.columns(b.name)))
        else:
            items += _part_items(et, entry, where, lay)
    return ToleranceSpec(tuple(items), lay.count, lay.wg_orders, costs)
