"""The ``[tolerances]`` table (mm) into a :class:`~swingdrive.analysis.tolerance.ToleranceSpec`.

What a tolerance means (normal three-sigma band, uniform band, position tolerance drawn over a
disc) is stated in :mod:`swingdrive.analysis.tolerance`; this module checks the table and maps each
entry onto the columns of the design's parameter vector.
"""

from __future__ import annotations

import numpy as np

from swingdrive.analysis.tolerance import DISTRIBUTIONS, ToleranceItem, ToleranceSpec, default_tolerance_spec
from swingdrive.exceptions import ConfigError
from swingdrive.te.errors import ERROR_KEYS, PAPER_ERROR_MM, parameter_names
from swingdrive.validation import as_table, check_keys, harmonic_entries, require_number

DEFAULT_TOLERANCE_MM = PAPER_ERROR_MM  # the paper's study condition (Wei 2020, sect. 5): 0.006 mm each


DEFAULT_DISTRIBUTION = "normal"


DEFAULT_COST = 1.0  # cost factor c_k [cost unit x mm]: all errors equally expensive unless told


_SCALAR_PARTS = {"wg_profile": ("constant", "harmonics"), "ring_profile": ("form", "radial", "pitch")}


_ENTRY_KEYS_SCALAR = ("tolerance", "distribution", "cost")


_ENTRY_KEYS_ECC = ("tolerance", "cost")


_ECCENTRICITIES = ("wg_eccentricity", "rod_eccentricity", "ring_eccentricity")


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
    return {
        "wg_eccentricity": {"tolerance": t},
        "wg_profile": {"tolerance": t, "distribution": DEFAULT_DISTRIBUTION},
        "rod_eccentricity": {"tolerance": t},
        "rod_length": {"tolerance": t, "distribution": DEFAULT_DISTRIBUTION},
        "ring_eccentricity": {"tolerance": t},
        "ring_profile": {"tolerance": t, "distribution": DEFAULT_DISTRIBUTION},
    }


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
    # WG harmonic orders must be known to lay out the parameter vector
    wg_orders: list[int] = []
    wg = table.get("wg_profile")
    if isinstance(wg, dict):
        for hw, _, order in harmonic_entries(wg.get("harmonics", []), "[tolerances].wg_profile.harmonics"):
            if order in wg_orders:
                raise ConfigError(f"{hw}.order={order}: given twice; one entry per harmonic order")
            wg_orders.append(order)
    wg_orders = tuple(wg_orders)
    names = parameter_names(design, wg_orders)
    col = {n: i for i, n in enumerate(names)}
    zb, zk = design.movable_teeth, design.ring_teeth
    items, costs = [], {}

    def scalar_item(group, name, entry, where, cols):
        entry = as_table(entry, where)
        check_keys(entry, ("tolerance", "distribution"), where)
        return ToleranceItem(group, name, _distribution(entry, where), False, _tolerance_value(entry, where), np.asarray(cols))

    for key in ERROR_KEYS:
        if key not in table:
            continue
        where = f"[tolerances].{key}"
        entry = as_table(table[key], where)
        costs[key] = _cost(entry, where)
        if key in _ECCENTRICITIES:
            check_keys(entry, _ENTRY_KEYS_ECC, where)
            t = _tolerance_value(entry, where)
            if key == "wg_eccentricity":
                cols = [[col["wg_ecc_x"], col["wg_ecc_y"]]]
            elif key == "ring_eccentricity":
                cols = [[col["ring_ecc_x"], col["ring_ecc_y"]]]
            else:
                cols = [[col[f"rod_ecc_x[{j}]"], col[f"rod_ecc_y[{j}]"]] for j in range(zb)]
            items.append(ToleranceItem(key, key, "disc", True, t, np.asarray(cols)))
        elif key == "rod_length":
            check_keys(entry, _ENTRY_KEYS_SCALAR, where)
            items.append(ToleranceItem(key, key, _distribution(entry, where), False, _tolerance_value(entry, where),
                                       np.array([col[f"rod_length[{j}]"] for j in range(zb)])))
        else:
            parts = _SCALAR_PARTS[key]
            if "tolerance" in entry:  # shorthand: one tolerance for every part
                check_keys(entry, _ENTRY_KEYS_SCALAR, where)
                if key == "wg_profile":
                    entry = {"constant": {k: entry[k] for k in ("tolerance", "distribution") if k in entry}}
                else:
                    entry = {p: {k: entry[k] for k in ("tolerance", "distribution") if k in entry} for p in parts}
            else:
                check_keys(entry, parts + ("cost",), where)
                if not any(p in entry for p in parts):
                    raise ConfigError(f"{where}: give 'tolerance' or at least one of {', '.join(parts)}")
            if key == "wg_profile":
                if "constant" in entry:
                    items.append(scalar_item(key, "wg_profile.constant", entry["constant"], f"{where}.constant",
                                             [col["wg_profile_const"]]))
                harmonics = entry.get("harmonics", []) or []
                if not isinstance(harmonics, list):
                    raise ConfigError(f"{where}.harmonics={harmonics!r}: must be a list of tables")
                for k, h in enumerate(harmonics):
                    hw = f"{where}.harmonics[{k}]"
                    check_keys(h, ("order", "tolerance", "distribution"), hw)
                    o = h["order"]
                    items.append(ToleranceItem(key, f"wg_profile.harmonics[{k}]", _distribution(h, hw), True,
                                               _tolerance_value(h, hw),
                                               np.array([[col[f"wg_profile_cos[{o}]"], col[f"wg_profile_sin[{o}]"]]])))
            else:
                if "form" in entry:
                    items.append(scalar_item(key, "ring_profile.form", entry["form"], f"{where}.form", [col["ring_form"]]))
                if "radial" in entry:
                    items.append(scalar_item(key, "ring_profile.radial", entry["radial"], f"{where}.radial",
                                             [col[f"ring_radial[{k}]"] for k in range(zk)]))
                if "pitch" in entry:
                    items.append(scalar_item(key, "ring_profile.pitch", entry["pitch"], f"{where}.pitch",
                                             [col[f"ring_pitch[{k}]"] for k in range(zk)]))
    return ToleranceSpec(tuple(items), len(names), wg_orders, costs)

