"""The checks every input goes through, in one place: is it a number, an integer, one of the choices?

A ``bool`` is an ``int`` in Python, so ``isinstance(True, int)`` holds and ``True`` would pass as the
number 1; a user who typed ``samples = true`` made a mistake, and these tests say so. NumPy scalars
(``np.float64``, ``np.int64``) are numbers like the built-in ones. The callers raise the error: they
know the parameter's name and the rule, which the message must state (STYLE.md, "Errors a user can
act on").
"""

from __future__ import annotations

import difflib
import math
import numbers
from typing import Any

from swingdrive.exceptions import ConfigError


def is_real(value) -> bool:
    """``value`` is a real number (int, float or a NumPy scalar of either), not a bool. It may be inf or nan."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def is_integer(value) -> bool:
    """``value`` is an integer (int or a NumPy integer), not a bool and not an integral float such as ``2.0``."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def check_choice(name: str, value, choices):
    """``value`` if it is one of ``choices``, else :class:`ConfigError` ``name=value: choose one of a, b``."""
    if value not in choices:
        raise ConfigError(f"{name}={value!r}: choose one of {', '.join(map(str, choices))}")
    return value


def check_keys(table: dict, allowed, where: str) -> None:
    """Raise :class:`ConfigError` for any key of ``table`` not in ``allowed``."""
    for key in table:
        if key not in allowed:
            hint = difflib.get_close_matches(key, list(allowed), n=1)
            did = f" (did you mean {hint[0]!r}?)" if hint else ""
            raise ConfigError(f"{where}: unknown key {key!r}{did}; valid keys: {', '.join(allowed)}")


def require_number(value, where: str, *, unit: str = "", allow_negative: bool = True) -> float:
    """A finite real number, or :class:`ConfigError` naming ``where``."""
    if not is_real(value):
        raise ConfigError(f"{where}={value!r}: must be a number{f' [{unit}]' if unit else ''}")
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(f"{where}={value}: must be finite")
    if not allow_negative and value < 0:
        raise ConfigError(f"{where}={value:g}{f' {unit}' if unit else ''}: must not be negative")
    return value


def as_table(value: Any, where: str) -> dict:
    """``value`` itself if it is a table (dict), or :class:`ConfigError` naming ``where``."""
    if not isinstance(value, dict):
        raise ConfigError(f"{where}={value!r}: must be a table {{...}}")
    return value


def harmonic_entries(harmonics, where: str) -> list:
    """Check a list of ``{order, ...}`` tables (WG profile harmonics) and return ``(where_k, table, order)``
    for each: the list must be a list, each entry a table with a positive integer ``order``."""
    if not isinstance(harmonics, list):
        raise ConfigError(f"{where}={harmonics!r}: must be a list of tables")
    out = []
    for k, h in enumerate(harmonics):
        hw = f"{where}[{k}]"
        h = as_table(h, hw)
        order = h.get("order")
        if not is_integer(order) or order < 1:
            raise ConfigError(f"{hw}.order={order!r}: must be a positive integer")
        out.append((hw, h, order))
    return out



def is_finite_real(value) -> bool:
    """``value`` is a real number (see :func:`is_real`) and finite."""
    return is_real(value) and math.isfinite(value)


def require_integer(value, where: str, *, minimum: int = 1) -> int:
    """An integer of at least ``minimum``, or :class:`ConfigError` naming ``where``, the value and the rule."""
    if not is_integer(value) or value < minimum:
        rule = {1: "a positive integer", 0: "a non-negative integer"}.get(minimum, f"an integer of at least {minimum}")
        raise ConfigError(f"{where}={value!r}: must be {rule}")
    return int(value)
