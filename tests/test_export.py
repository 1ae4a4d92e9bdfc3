"""Manufacturing exports: the polyline follows the true profile within the chord tolerance.

Truth tests: a DXF written by the library, read back with ezdxf, holds one closed polyline per
member whose vertices lie on the true actual profile and from which no point of the true profile
(sampled far more densely than the polyline) departs by more than the tolerance. CSV and SVG carry
the same vertices. Undercut profiles and unwritable paths are refused with clear errors.
"""

import csv
import xml.etree.ElementTree as ET

import ezdxf
import numpy as np
import pytest
from scipy.spatial import cKDTree

from swingdrive.design import Design
from swingdrive.exceptions import ConfigError, DesignError
from swingdrive.geometry import actual_profile, profile_polyline
from swingdrive.io.export import export_profiles


def _true_profile(design, member, per_cycle=20000):
    cycles = design.waves if member == "wg" else design.ring_teeth
    u = np.linspace(0.0, 2.0 * np.pi * cycles, per_cycle * cycles, endpoint=False)
    return actual_profile(design, u, member)


def _segment_distance(p, a, b):
    """Distance from points ``p`` to segments ``a-b`` (written here, independent of the library)."""
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, -1) / np.sum(ab * ab, -1), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=-1)


def _deviation_from_polyline(points, vertices):
    """Largest distance from ``points`` to the closed polyline through ``vertices`` [mm].

    For each point the nearest three vertices are found; the nearest segment is one adjacent to
    them (the polyline is fine and the curve free of undercut)."""
    n = len(vertices)
    tree = cKDTree(vertices)
    _, idx = tree.query(points, k=3)
    best = np.full(len(points), np.inf)
    for k in range(3):
        for step in (-1, 1):
            a = vertices[idx[:, k]]
            b = vertices[(idx[:, k] + step) % n]
            best = np.minimum(best, _segment_distance(points, a, b))
    return best.max()


@pytest.mark.parametrize("tol", [1e-3, 1e-2])
def test_dxf_round_trip_within_chord_tolerance(tmp_path, tol):
    d = Design()
    out = tmp_path / "drive.dxf"
    result = export_profiles(d, out, member="both", chord_tol=tol)
    doc = ezdxf.readfile(out)
    assert doc.header["$INSUNITS"] == 4  # millimetres
    polys = {e.dxf.layer: e for e in doc.modelspace().query("LWPOLYLINE")}
    assert set(polys) == {"WG", "RING"}
    for member, layer in (("wg", "WG"), ("ring", "RING")):
        e = polys[layer]
        assert e.closed
        vertices = np.array([(x, y) for x, y in e.get_points("xy")])
        assert len(vertices) == result["members"][member]["vertices"]
        true = _true_profile(d, member)
        # vertices lie on the curve: within the dense sampling's half spacing (< 0.2 um here)
        spacing = np.linalg.norm(np.diff(true, axis=0), axis=-1).max()
        assert cKDTree(true).query(vertices)[0].max() < spacing
        # the curve never departs from the polyline by more than the tolerance; the dense samples
        # are 1/20000 of a cycle apart, so their max misses the true max by a negligible amount
        dev = _deviation_from_polyline(true, vertices)
        assert dev <= tol
        # ...and the tolerance is used, not wasted on needless vertices (sagitta ~ h^2: a polyline
        # at a quarter of the allowed deviation would have twice the vertices it needs)
        assert dev > 0.25 * tol


def test_vertex_count_follows_the_sagitta_law():
    # Sagitta = rho (1 - cos(dtheta/2)) ~ rho dtheta^2 / 8: a 100x finer tolerance needs ~10x the
    # segments (between 7x and 13x allows for the splitting's factor-of-two granularity).
    d = Design()
    coarse = len(profile_polyline(d, "ring", 1e-2).points)
    fine = len(profile_polyline(d, "ring", 1e-4).points)
    assert 7 < fine / coarse < 13


def test_polyline_is_closed_counter_clockwise_and_periodic():
    d = Design()
    for member in ("wg", "ring"):
        p = profile_polyline(d, member)
        x, y = p.points[:, 0], p.points[:, 1]
        area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
        assert area > 0  # counter-clockwise (DXF/CAD convention)
        assert not np.allclose(p.points[0], p.points[-1])  # first vertex not repeated
        np.testing.assert_allclose(p.points, actual_profile(d, p.phase, member), atol=1e-12)


def test_csv_and_svg_carry_the_same_vertices(tmp_path):
    d = Design()
    export_profiles(d, tmp_path / "p.csv", member="both")
    export_profiles(d, tmp_path / "p.svg", member="ring")
    with open(tmp_path / "p.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert rows[0].keys() == {"member", "x_mm", "y_mm"}
    ring_csv = np.array([(float(r["x_mm"]), float(r["y_mm"])) for r in rows if r["member"] == "ring"])
    ring = profile_polyline(d, "ring").points
    np.testing.assert_allclose(ring_csv, ring, atol=1e-9)  # 9 decimals written
    root = ET.parse(tmp_path / "p.svg").getroot()
    assert root.get("width").endswith("mm")
    paths = root.findall(".//{http://www.w3.org/2000/svg}path")
    assert [p.get("id") for p in paths] == ["ring"]
    tokens = paths[0].get("d").replace("M", " ").replace("L", " ").replace("Z", " ").split()
    svg_pts = np.array(tokens, dtype=float).reshape(-1, 2)
    np.testing.assert_allclose(svg_pts, ring, atol=1e-6)  # 6 decimals written


def test_undercut_profile_is_not_exported(tmp_path):
    with pytest.raises(DesignError, match=r"swing_coefficient=0.25 rad: the ring profile is undercut .* cannot be exported"):
        export_profiles(Design(swing_coefficient=0.25), tmp_path / "x.dxf", member="ring")
    # the WG of the same design is fine
    export_profiles(Design(swing_coefficient=0.25), tmp_path / "x.dxf", member="wg")


def test_export_errors_name_the_parameter(tmp_path):
    d = Design()
    with pytest.raises(ConfigError, match=r"path='.*': cannot write the file"):
        export_profiles(d, tmp_path / "missing" / "p.csv")
    with pytest.raises(ConfigError, match=r"fmt='txt': choose one of csv, dxf, svg"):
        export_profiles(d, tmp_path / "p.txt")
    with pytest.raises(ConfigError, match=r"member='rod': choose wg, ring or both"):
        export_profiles(d, tmp_path / "p.csv", member="rod")
    with pytest.raises(DesignError, match=r"chord_tol=0 mm: must be a positive number"):
        profile_polyline(d, "wg", 0)
