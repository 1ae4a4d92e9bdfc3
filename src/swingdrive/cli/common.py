"""Helpers shared by the CLI modules: config argument, angle lists, output paths, JSON output."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from swingdrive.exceptions import ConfigError
from swingdrive.io.jsonable import to_jsonable  # noqa: F401  (re-exported: swingdrive.cli.common.to_jsonable)


def add_config_argument(parser) -> None:
    """Add the optional positional ``config`` argument (a TOML file; default the paper's drive)."""
    parser.add_argument("config", nargs="?", default=None, help="TOML config file (default: the paper's drive, no errors)")


MAX_ANGLE_DEG = 1.0e7  # [deg] ~28 000 turns; beyond, a double keeps less than ~1e-9 deg of the angle


def parse_angle_list(text: str, name: str = "--wg-angle") -> np.ndarray:
    """Comma-separated angles in degrees -> array [deg]."""
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ConfigError(f"{name}={text!r}: must be comma-separated numbers in degrees") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{name}={text!r}: must be one or more finite numbers in degrees")
    if max(abs(v) for v in values) > MAX_ANGLE_DEG:
        raise ConfigError(f"{name}={text!r}: each angle must lie within +-{MAX_ANGLE_DEG:.0e} deg")
    return np.array(values)


def plot_suffixes() -> tuple[str, ...]:
    """File name endings matplotlib can write (``.png``, ``.svg``, ``.pdf``, ...)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple(f".{ext}" for ext in FigureCanvasBase.get_supported_filetypes())


def out_path(text: str, name: str, suffixes: tuple[str, ...] | None = None) -> Path:
    """An output file given on the command line, checked before any work is done.

    A :class:`ConfigError` names the option when the path is a folder, its folder does not exist,
    its ending is not one of ``suffixes`` (case-insensitive), or the file cannot be created there.
    Nothing is left behind by the check: an existing file is not touched.
    """
    path = Path(text)
    if path.is_dir():
        raise ConfigError(f"{name}={text!r}: is a directory, expected a file path")
    if not path.parent.exists():
        raise ConfigError(f"{name}={text!r}: the folder {str(path.parent)!r} does not exist")
    if suffixes and not path.name.lower().endswith(tuple(s.lower() for s in suffixes)):
        raise ConfigError(f"{name}={text!r}: the file name must end in one of {', '.join(suffixes)}")
    if path.exists():
        if not os.access(path, os.W_OK):
            raise ConfigError(f"{name}={text!r}: cannot write the file (permission denied)")
    else:
        try:
            with open(path, "xb"):
                pass
        except OSError as exc:
            raise ConfigError(f"{name}={text!r}: cannot write the file ({exc.strerror or exc})") from None
        path.unlink()
    return path


def plot_path(text: str | None, name: str = "--plot") -> Path | None:
    """:func:`out_path` for a figure: the ending must be a format matplotlib writes."""
    return None if text is None else out_path(text, name, plot_suffixes())


def bounded_number(name: str, *, unit: str = "", integer: bool = False, minimum=None, maximum=None,
                   min_inclusive: bool = True):
    """An ``argparse`` type: a finite number (an integer with ``integer``) within the given bounds.

    The error names the option, the value and the rule, e.g.
    ``argument --dpi: '0': must be an integer from 10 to 2400 [dots per inch]``.
    """
    what = "an integer" if integer else "a number"
    if minimum is not None and maximum is not None:
        rule = f"{what} from {minimum:g} to {maximum:g}" if min_inclusive else f"{what} above {minimum:g} and at most {maximum:g}"
    elif minimum is not None:
        rule = f"{what} {'>=' if min_inclusive else '>'} {minimum:g}"
    elif maximum is not None:
        rule = f"{what} <= {maximum:g}"
    else:
        rule = f"a finite {what[2:] if integer else 'number'}"
    rule = f"must be {rule}{f' [{unit}]' if unit else ''}"

    def convert(text):
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: {rule}") from None
        bad = not math.isfinite(value)
        if not bad and minimum is not None:
            bad = value < minimum if min_inclusive else value <= minimum
        if not bad and maximum is not None:
            bad = value > maximum
        if bad:
            raise argparse.ArgumentTypeError(f"{text!r}: {rule}")
        return value

    convert.__name__ = name
    return convert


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


def print_json(obj) -> None:
    """Print ``obj`` as one JSON document on stdout (:func:`to_jsonable`: NaN as ``null``, infinity as ``"inf"``)."""
    json.dump(to_jsonable(obj), sys.stdout, indent=1, allow_nan=False)
    sys.stdout.write("\n")


def plot_and_json(result, args, png, module: str, function: str) -> bool:
    """Draw ``result`` to ``png`` (if given) and print its ``to_dict()`` under ``--json``.

    The plot function ``module.function(result, png)`` is imported only when a plot is asked for
    (Matplotlib stays out of a plain run). Returns True when the JSON went out: the command is done.
    """
    if png:
        import importlib

        getattr(importlib.import_module(module), function)(result, png)
    if args.json:
        print_json(result.to_dict())
        return True
    return False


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


def warn(message: str) -> None:
    """A warning on stderr (stdout stays clean for ``--json``)."""
    print(f"swingdrive: warning: {message}", file=sys.stderr)


def load_config_warned(path):
    """:func:`swingdrive.config.load_config`, then a warning on stderr for each undercut profile (the
    models assume one contact per roller, which an undercut, looping, profile does not give) and for each
    design rule the drive fails (:func:`swingdrive.checks.design_checks`: e.g. a self-locking stage, whose
    TE figures describe a mechanism that does not turn)."""
    from swingdrive.checks import design_checks
    from swingdrive.config import load_config
    from swingdrive.geometry import profile_checks

    cfg = load_config(path)
    for message in profile_checks(cfg.design).messages():
        warn(message)
    for check in design_checks(cfg.design):
        if check.status == "fail" and not check.name.startswith("undercut"):  # undercuts: warned just above
            warn(f"design rule failed, {check.name}: {check.message}")
    return cfg

