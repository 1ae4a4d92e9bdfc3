"""Export the actual profiles of the wave generator and the ring for manufacturing.

What a workshop needs is the curve the tool must follow: the actual profile (the envelope of the
roller, MODEL.md sect. 4) of the whole member in its body frame, centred on the axis, in mm. The
curve is exported as a closed polyline whose vertices lie exactly on the curve and whose chords
depart from it by at most a user-set tolerance (default 1 um, well inside the 6 um component
errors that Wei 2020, sect. 5 studies): see :func:`swingdrive.geometry.profile_polyline` for how
the spacing follows the curvature. Three formats:

- CSV: ``member,x_mm,y_mm``, one vertex per row, the first vertex not repeated;
- DXF (ezdxf, R2010, ``$INSUNITS`` = mm): one closed LWPOLYLINE per member on layer ``WG`` or
  ``RING``, coordinates at full double precision;
- SVG: one closed ``<path>`` per member, width and height in mm, y axis pointing up as in the
  model frame (the drawing is flipped with a transform, coordinates are written unchanged).

An undercut profile loops and has no manufacturable shape; exporting it is refused with a
:class:`~swingdrive.exceptions.DesignError`. A file that cannot be written raises
:class:`~swingdrive.exceptions.ConfigError` naming the path.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swingdrive.exceptions import ConfigError
from swingdrive.geometry import DEFAULT_CHORD_TOL, profile_polyline

EXPORT_FORMATS = ("csv", "dxf", "svg")
MEMBERS = ("wg", "ring")
DXF_LAYERS = {"wg": "WG", "ring": "RING"}
SVG_MARGIN_MM = 2.0  # blank border around the outline in the SVG page [mm]


def _members(member: str) -> tuple[str, ...]:
    if member == "both":
        return MEMBERS
    if member in MEMBERS:
        return (member,)
    raise ConfigError(f"member={member!r}: choose wg, ring or both")


def _cannot_write(path, exc) -> ConfigError:
    reason = getattr(exc, "strerror", None) or str(exc)
    return ConfigError(f"path={str(path)!r}: cannot write the file ({reason})")


def write_csv(polylines, path) -> None:
    """Write polylines as CSV ``member,x_mm,y_mm`` [mm]."""
    lines = ["member,x_mm,y_mm"]
    for poly in polylines:
        lines += [f"{poly.member},{x:.9f},{y:.9f}" for x, y in poly.points]
    try:
        Path(path).write_text("\n".join(lines) + "\n")
    except OSError as exc:
        raise _cannot_write(path, exc) from None


def write_dxf(polylines, path) -> None:
    """Write each polyline as a closed LWPOLYLINE on its member's layer (units: mm)."""
    import ezdxf

    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = 4  # millimetres
    doc.header["$MEASUREMENT"] = 1  # metric
    msp = doc.modelspace()
    for poly in polylines:
        layer = DXF_LAYERS[poly.member]
        if layer not in doc.layers:
            doc.layers.add(layer)
        msp.add_lwpolyline([(float(x), float(y)) for x, y in poly.points], format="xy", close=True, dxfattribs={"layer": layer})
    try:
        doc.saveas(str(path))
    except OSError as exc:
        raise _cannot_write(path, exc) from None


def write_svg(polylines, path) -> None:
    """Write each polyline as a closed SVG path; page size in mm, model y axis up."""
    allpts = np.concatenate([p.points for p in polylines])
    lo = allpts.min(axis=0) - SVG_MARGIN_MM
    hi = allpts.max(axis=0) + SVG_MARGIN_MM
    w, h = hi - lo
    colour = {"wg": "#1f77b4", "ring": "#d62728"}
    parts = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.6f}mm" height="{h:.6f}mm" '
        f'viewBox="{lo[0]:.6f} {-hi[1]:.6f} {w:.6f} {h:.6f}">',
        '<g transform="scale(1,-1)" fill="none" stroke-width="0.1">',
    ]
    for poly in polylines:
        d = "M " + " L ".join(f"{x:.6f} {y:.6f}" for x, y in poly.points) + " Z"
        parts.append(f'<path id="{poly.member}" stroke="{colour[poly.member]}" d="{d}"/>')
    parts += ["</g>", "</svg>"]
    try:
        Path(path).write_text("\n".join(parts) + "\n")
    except OSError as exc:
        raise _cannot_write(path, exc) from None


WRITERS = {"csv": write_csv, "dxf": write_dxf, "svg": write_svg}


def export_profiles(design, path, fmt: str | None = None, member: str = "both", chord_tol: float = DEFAULT_CHORD_TOL) -> dict:
    """Export the actual profile(s) of a design to ``path``.

    Parameters
    ----------
    design : Design
    path : str or Path
        Output file.
    fmt : {"csv", "dxf", "svg"}, optional
        Format; default from the file extension.
    member : {"wg", "ring", "both"}
    chord_tol : float
        Largest distance between the curve and its polyline [mm].

    Returns
    -------
    dict
        ``file``, ``format``, ``chord_tol_mm`` and per member ``vertices`` and the measured
        ``max_chord_deviation_mm``.
    """
    path = Path(path)
    if fmt is None:
        fmt = path.suffix.lower().lstrip(".")
    if fmt not in EXPORT_FORMATS:
        raise ConfigError(f"fmt={fmt!r}: choose one of {', '.join(EXPORT_FORMATS)}")
    if path.is_dir():
        raise ConfigError(f"path={str(path)!r}: is a directory")
    polylines = [profile_polyline(design, m, chord_tol) for m in _members(member)]
    WRITERS[fmt](polylines, path)
    return {
        "file": str(path),
        "format": fmt,
        "chord_tol_mm": float(chord_tol),
        "members": {
            p.member: {"vertices": int(len(p.points)), "max_chord_deviation_mm": p.max_chord_deviation} for p in polylines
        },
    }
