"""CSV tables of results, written the same way by the CLI, the report and a notebook.

Every column name carries its unit (``_deg``, ``_arcsec``); an invalid point has an empty TE cell
(never ``nan``) and ``valid = 0``. Numbers are written with fixed precision: angles to 1e-6 deg,
TE to 10 significant digits in degrees and 7 in arcseconds, far below what any model resolves.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


def write_csv(path, header, rows) -> Path:
    """Write ``header`` and ``rows`` (lists of cells) to ``path`` as CSV; returns the path."""
    path = Path(path)
    with path.open("w", newline="", encoding="utf-8") as fh:  # headers carry units such as N·m
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    return path


def write_te_csv(path, result, *, jam: bool = False) -> Path:
    """A :class:`~swingdrive.te.api.TEResult` as one row per WG angle.

    Columns ``wg_angle_deg, ring_angle_deg, te_deg, te_arcsec, valid`` and, with ``jam``, the
    ``rigid`` combination's jam flag.
    """
    header = ["wg_angle_deg", "ring_angle_deg", "te_deg", "te_arcsec", "valid"] + (["jam"] if jam else [])
    rows = []
    for p in result.to_dict()["points"]:
        rows.append([f"{p['wg_angle_deg']:.6f}", f"{p['ring_angle_deg']:.6f}",
                     "" if p["te_deg"] is None else f"{p['te_deg']:.9e}",
                     "" if p["te_arcsec"] is None else f"{p['te_arcsec']:.6e}", int(p["valid"])]
                    + ([int(p["jam"])] if jam else []))
    return write_csv(path, header, rows)


def write_curve_csv(path, ring_angle, te_deg, valid) -> Path:
    """A TE curve over the ring angle: ``ring_angle_deg`` (from ``ring_angle`` [rad]), ``te_deg``, ``valid``."""
    rows = [[f"{q:.6f}", f"{t:.9e}" if ok else "", int(ok)]
            for q, t, ok in zip(np.degrees(ring_angle), te_deg, valid)]
    return write_csv(path, ["ring_angle_deg", "te_deg", "valid"], rows)
