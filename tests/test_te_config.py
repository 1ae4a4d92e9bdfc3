"""The [errors] table: parsing, and the exact messages of bad input."""

import math

import numpy as np
import pytest

from swingdrive import PAPER_DESIGN, Design
from swingdrive.config import errors_from_table
from swingdrive.exceptions import ConfigError

D = PAPER_DESIGN


def test_full_table_parses_with_units():
    e = errors_from_table({
        "wg_eccentricity": {"magnitude": 0.006, "phase_deg": 60},
        "wg_profile": {"constant": 0.001, "harmonics": [{"order": 2, "amplitude": 0.002, "phase_deg": 90}]},
        "rod_eccentricity": [{"magnitude": 0.001 * j, "phase_deg": 10 * j} for j in range(10)],
        "rod_length": 0.004,
        "ring_eccentricity": {"magnitude": 0.002},
        "ring_profile": {"form": 0.001, "radial": [0.001] * 12, "pitch": list(np.linspace(0, 0.011, 12))},
    }, D)
    np.testing.assert_allclose(e.wg_ecc, [0.003, 0.006 * math.sin(math.pi / 3)])
    assert e.wg_profile(np.array([math.pi / 4]))[0] == pytest.approx(0.001 + 0.002 * math.cos(math.pi / 2 - math.pi / 2))
    assert e.rod_length.tolist() == [0.004] * 10
    assert e.rod_ecc.shape == (10, 2)
    assert e.ring_pitch[-1] == pytest.approx(0.011)


@pytest.mark.parametrize("table, message", [
    ({"wg_eccentrcity": {}}, r"\[errors\]: unknown key 'wg_eccentrcity' \(did you mean 'wg_eccentricity'\?\)"),
    ({"rod_length": [0.1] * 9}, r"\[errors\]\.rod_length: a list of 9 values, expected 10"),
    ({"ring_profile": {"radial": [0.0] * 11}}, r"ring_profile\.radial: a list of 11 values, expected 12"),
    ({"rod_length": float("nan")}, r"\[errors\]\.rod_length=nan: must be finite"),
    ({"wg_eccentricity": {"magnitude": -1}}, r"wg_eccentricity\.magnitude=-1 mm: must not be negative"),
    ({"wg_eccentricity": {"magnitude": 0.1, "phase": 3}}, r"unknown key 'phase'"),
    ({"wg_profile": {"harmonics": [{"order": 0, "amplitude": 1}]}}, r"order=0: must be a positive integer"),
    ({"ring_profile": {"form": "big"}}, r"ring_profile\.form='big': must be a number \[mm\]"),
])
def test_bad_error_tables_are_rejected_with_the_rule(table, message):
    with pytest.raises(ConfigError, match=message):
        errors_from_table(table, D)


def test_measured_wg_profile_table(tmp_path):
    f = tmp_path / "wg.csv"
    ang = np.arange(0, 360, 10.0)
    f.write_text("angle_deg,deviation_mm\n" + "\n".join(f"{a},{0.001 * math.cos(math.radians(2 * a))}" for a in ang))
    before = f.read_bytes()
    e = errors_from_table({"wg_profile": {"table": "wg.csv"}}, D, base_dir=tmp_path)
    assert e.wg_profile(np.radians([20.0]))[0] == pytest.approx(0.001 * math.cos(math.radians(40)))
    assert f.read_bytes() == before  # the input file is never modified
    f.write_text("angle_deg,deviation_mm\n0,1\n10,nan\n20,1\n30,1\n")
    with pytest.raises(ConfigError, match="contains NaN"):
        errors_from_table({"wg_profile": {"table": str(f)}}, D)


def test_the_paper_defaults_are_one_definition_whichever_way_they_are_reached():
    """The paper's error set and tolerances (Wei 2020, sect. 5) built in the library equal the tables
    the config layer and the web form use, parsed: exactly, since both are the same 0.006 mm and 60 deg."""
    from swingdrive.analysis.tolerance import default_tolerance_spec
    from swingdrive.config import default_tolerance_table, paper_error_table, tolerances_from_table
    from swingdrive.te.errors import paper_errors

    for d in (Design(), Design(ring_teeth=16, waves=2)):
        assert np.array_equal(paper_errors(d).to_vector(), errors_from_table(paper_error_table(), d).to_vector())
        built, parsed = default_tolerance_spec(d), tolerances_from_table(default_tolerance_table(), d)
        assert built.to_dict() == parsed.to_dict() and built.costs == parsed.costs and built.n_params == parsed.n_params
        for a, b in zip(built.items, parsed.items, strict=True):
            assert (a.group, a.name, a.law, a.polar, a.tolerance) == (b.group, b.name, b.law, b.polar, b.tolerance)
            assert np.array_equal(a.columns, b.columns)
        assert tolerances_from_table(None, d).to_dict() == built.to_dict()
