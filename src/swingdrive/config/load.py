"""The ``[load]`` table (N·m, mm, N/mm, GPa, MPa, N·m/arcmin) into a :class:`~swingdrive.load.spec.LoadSpec`.

The contact laws and what each key means are in :mod:`swingdrive.load.spec`.
"""

from __future__ import annotations

import math

from swingdrive.exceptions import ConfigError
from swingdrive.load.spec import CONTACT_LAWS, LOAD_KEYS, PARTS, STEEL_E_GPA, STEEL_NU, LoadSpec
from swingdrive.validation import check_keys, is_real


def _number(value, where: str, unit: str, *, positive: bool = True, bounds=None) -> float:
    if not is_real(value):
        raise ConfigError(f"{where}={value!r}: must be a number [{unit}]")
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(f"{where}={value}: must be finite [{unit}]")
    if positive and value <= 0:
        raise ConfigError(f"{where}={value:g} {unit}: must be positive")
    if bounds is not None and not bounds[0] < value < bounds[1]:
        raise ConfigError(f"{where}={value:g}: must lie in ({bounds[0]:g}, {bounds[1]:g})")
    return value


def _per_part(value, where: str, unit: str, default: float, bounds=None) -> tuple:
    if isinstance(value, dict):
        check_keys(value, PARTS, where)
        vals = {p: _number(value[p], f"{where}.{p}", unit, bounds=bounds) if p in value else default for p in PARTS}
    else:
        v = _number(value, where, unit, bounds=bounds)
        vals = {p: v for p in PARTS}
    return tuple((p, vals[p]) for p in PARTS)


def load_spec_from_table(table: dict | None) -> LoadSpec:
    """Parse and check a ``[load]`` table; every error names the key, the value and the rule.

    Parameters
    ----------
    table : dict or None
        The TOML table (units: N·m, mm, N/mm, GPa, MPa, N·m/arcmin); ``None`` or empty gives the
        defaults (paper's rig load 20 N·m, Hertz law, steel, 10 mm face width).
    """
    table = dict(table or {})
    check_keys(table, LOAD_KEYS, "[load]")
    kw = {}
    if "torque" in table:
        kw["torque"] = _number(table["torque"], "[load].torque", "N·m", positive=False)
    for key, unit in (("rated_torque", "N·m"), ("face_width", "mm"), ("contact_stiffness", "N/mm"),
                      ("allowable_pressure", "MPa"), ("structure_stiffness", "N·m/arcmin")):
        if key in table:
            kw[key] = _number(table[key], f"[load].{key}", unit)
    if "contact_law" in table:
        law = table["contact_law"]
        if law not in CONTACT_LAWS:
            raise ConfigError(f"[load].contact_law={law!r}: choose one of {', '.join(CONTACT_LAWS)}")
        kw["contact_law"] = law
    if "youngs_modulus" in table:
        kw["youngs_modulus"] = _per_part(table["youngs_modulus"], "[load].youngs_modulus", "GPa", STEEL_E_GPA)
    if "poisson_ratio" in table:
        kw["poisson_ratio"] = _per_part(table["poisson_ratio"], "[load].poisson_ratio", "-", STEEL_NU,
                                        bounds=(-1.0, 0.5))
    if kw.get("contact_law", "hertz") == "hertz" and "contact_stiffness" in kw:
        raise ConfigError(f"[load].contact_stiffness={kw['contact_stiffness']:g} N/mm: only used with "
                          "contact_law = 'linear' (the Hertz law takes its stiffness from the geometry)")
    return LoadSpec(**kw)

