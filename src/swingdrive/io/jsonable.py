"""Results as plain JSON values: what the CLI's ``--json`` prints and the web app's API returns.

NumPy arrays become lists, NumPy scalars Python numbers. JSON has no NaN nor infinity, so
(docs/json.md): an infinite value becomes the string ``"inf"`` or ``"-inf"`` (e.g. a radius of
curvature on a straight flank), a NaN (an undefined value, e.g. a TE where no tooth drives)
becomes ``null``: a reader sees "no value" rather than a number that is not one.
"""

from __future__ import annotations

import math

import numpy as np

JSON_INFINITY = {1: "inf", -1: "-inf"}  # JSON has no infinity: an infinite number is the string "inf" / "-inf"


def to_jsonable(obj):
    """``obj`` with every dict, list, tuple and NumPy value turned into JSON-ready Python values.

    Dicts keep their keys, tuples become lists, arrays ``tolist()``, infinite floats ``"inf"`` /
    ``"-inf"``, NaN ``None``; anything else (str, int, bool, None) is returned as it is.
    """
    if isinstance(obj, dict):
        return {k: to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        if math.isinf(v):
            return JSON_INFINITY[1 if v > 0 else -1]
        return v if math.isfinite(v) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
