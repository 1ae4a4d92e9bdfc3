"""TOML text of config tables: the one writer of the project (``tomli_w``; the reader is ``tomllib``).

Used wherever swingdrive writes a config a user will read back: the design files of a front
(``swingdrive optimize``) and the web app's "save config". Floats are written with ``repr``, which
round-trips exactly, so a config read back holds the numbers that were written, bit for bit. A
non-finite number is refused: no config key takes one.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
import tomli_w

from swingdrive.exceptions import ConfigError


def _plain(value, where: str):
    """``value`` with NumPy scalars as Python numbers and tuples as lists; a non-finite float is an error."""
    if isinstance(value, dict):
        return {str(k): _plain(v, f"{where}.{k}" if where else str(k)) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{where}={value!r}: cannot be written to a config (TOML keys take finite numbers)")
        return value
    if isinstance(value, str):
        return value
    raise ConfigError(f"{where}: cannot write a {type(value).__name__} to TOML")


def dumps_config(tables: dict, header: str = "") -> str:
    """A TOML document of ``{section: table}``; empty sections are left out, ``header`` becomes ``#`` comments.

    Nested tables become ``[section.key]`` tables; lists of numbers stay inline.
    """
    data = {name: t for name, t in _plain(tables, "").items() if t}
    head = "".join(f"# {line}\n" for line in header.splitlines()) + ("\n" if header else "")
    return head + tomli_w.dumps(data)
