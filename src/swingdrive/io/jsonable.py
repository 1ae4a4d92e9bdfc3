"""Results as plain JSON values: what the CLI's ``--json`` prints and the web app's API returns.

NumPy arrays become lists, NumPy scalars Python numbers, and a value that is not finite (NaN at a
dwell point, an infinite radius of curvature) becomes ``null``: JSON has no NaN, and a reader
should see "no value" rather than a number that is not one.
"""

from __future__ import annotations

import math

import numpy as np


def to_jsonable(obj):
    """``obj`` with every dict, list, tuple and NumPy value turned into JSON-ready Python values.

    Dicts keep their keys, tuples become lists, arrays ``tolist()``, floats that are not finite
    ``None``; anything else (str, int, bool, None) is returned as it is.
    """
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
