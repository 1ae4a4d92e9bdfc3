"""Helpers shared by the CLI modules: config argument, angle lists, JSON output."""

from __future__ import annotations

import json
import math
import sys

import numpy as np

from swingdrive.exceptions import ConfigError


def add_config_argument(parser) -> None:
    parser.add_argument("config", nargs="?", default=None, help="TOML config file (default: the paper's drive, no errors)")


def parse_angle_list(text: str, name: str = "--wg-angle") -> np.ndarray:
    """Comma-separated angles in degrees -> array [deg]."""
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ConfigError(f"{name}={text!r}: must be comma-separated numbers in degrees") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{name}={text!r}: must be one or more finite numbers in degrees")
    return np.array(values)


def positive_float(text: str, name: str, unit: str = "") -> float:
    """A finite positive number given on the command line, or a :class:`ConfigError` naming the option."""
    rule = f"must be a positive number{f' [{unit}]' if unit else ''}"
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"{name}={text!r}: {rule}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise ConfigError(f"{name}={text!r}: {rule}")
    return value


def to_jsonable(obj):
    if isinstance(obj, dict):
        return {k: to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def print_json(obj) -> None:
    json.dump(to_jsonable(obj), sys.stdout, indent=1, allow_nan=False)
    sys.stdout.write("\n")


def print_table(rows, headers=None) -> None:
    """Plain aligned text table on stdout."""
    rows = [[str(c) for c in row] for row in rows]
    if headers:
        rows = [list(headers)] + rows
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for k, row in enumerate(rows):
        print("  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip())
        if headers and k == 0:
            print("  ".join("-" * w for w in widths))
