"""The checks every input goes through, in one place: is it a number, an integer, one of the choices?

A ``bool`` is an ``int`` in Python, so ``isinstance(True, int)`` holds and ``True`` would pass as the
number 1; a user who typed ``samples = true`` made a mistake, and these tests say so. NumPy scalars
(``np.float64``, ``np.int64``) are numbers like the built-in ones. The callers raise the error: they
know the parameter's name and the rule, which the message must state (STYLE.md, "Errors a user can
act on").
"""

from __future__ import annotations

import numbers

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
