"""The numbers docs/model.md quotes, recomputed with the settings it states, so the page cannot drift.

Each figure is asserted to the precision the page prints it with (half a unit of its last digit).
They are measurements of this code on the paper's drive: regression, not truth, except where a
comment gives the closed form. Where the page states a comparison ("more than 3x", "stays positive"),
the comparison is asserted.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pytest

from swingdrive import Design
from swingdrive.analysis.tolerance import monte_carlo
from swingdrive.te import paper_errors, transmission_error
from swingdrive.te.study import paper_study, verify

ROOT = Path(__file__).resolve().parents[1]

D = Design()
ARCSEC_PER_RAD = 180.0 / math.pi * 3600.0


def quoted(value, digits):
    """pytest.approx to half a unit of the last quoted decimal."""
    return pytest.approx(value, abs=0.5 * 10.0**-digits)


@pytest.fixture(scope="module")
def study():
    return paper_study(D)  # the paper's conditions, one tooth, 0.25 deg WG steps (`swingdrive paper`)


def _summary(study, group):
    return next(row for row in study.to_dict()["summary"] if row["error"] == group)


def test_pitch_radius_is_the_pin_radius_at_mid_swing():
    # closed form: |O O1| at beta0 + A, cos(beta0) = (rc^2 + l^2 - (r0 + r)^2) / (2 rc l)
    beta0 = math.acos((48.0**2 + 12.0**2 - 46.0**2) / (2 * 48.0 * 12.0))
    expected = math.sqrt(48.0**2 + 12.0**2 - 2 * 48.0 * 12.0 * math.cos(beta0 + 0.18))
    assert D.pitch_radius == pytest.approx(expected, rel=1e-14)
    assert D.pitch_radius == quoted(48.154, 3)


def test_unsolved_exact_tooth_points_of_the_paper_error_set():
    res = transmission_error(D, paper_errors(D), model="exact", combine="loaded", step_deg=0.1)
    assert res.per_tooth.size == 216_000
    assert res.info["unsolved_tooth_points"] == 272


def test_the_printed_rod_length_and_eccentricity_terms(study):
    rod = _summary(study, "rod_length")
    assert rod["paper_max_abs_deg"] == quoted(0.062, 3)
    assert rod["exact_max_abs_deg"] == quoted(0.0062, 4)
    assert rod["exact_mid_lift_deg"] == quoted(-0.0060, 4)  # "a nearly constant TE of -0.0060 deg"
    assert rod["exact_peak_to_peak_deg"] == quoted(0.0003, 4)
    ecc = _summary(study, "rod_eccentricity")
    assert ecc["paper_max_abs_deg"] == quoted(0.179, 3)
    assert ecc["exact_max_abs_deg"] == quoted(0.0061, 4)


def test_unsigned_distances_keep_the_printed_wg_profile_curve_positive(study):
    wg = _summary(study, "wg_profile")
    assert wg["exact_max_abs_deg"] == quoted(0.10, 2)
    assert wg["exact_peak_to_peak_deg"] == quoted(0.196, 3)
    assert wg["paper_peak_to_peak_deg"] == quoted(0.080, 3)
    curve = study.curves[("wg_profile", "paper")]
    assert np.all(curve.te[curve.valid] >= 0.0)  # "the printed model stays positive"
    exact = study.curves[("wg_profile", "exact")]
    te = exact.te_deg[exact.valid]
    assert te.max() == quoted(0.10, 2) and te.min() == quoted(-0.10, 2)  # "swings between +0.10 and -0.10"


def test_ring_eccentricity_has_the_wrong_sign_in_the_printed_model(study):
    ring = _summary(study, "ring_eccentricity")
    assert ring["paper_mid_lift_deg"] == quoted(0.0088, 4)
    assert ring["exact_mid_lift_deg"] == quoted(-0.0088, 4)


def test_periodicity_and_ranking_of_the_papers_study(study):
    d = study.to_dict()
    for model in ("linear", "exact"):
        f = d["facts"][model]
        assert f["wg_eccentric_repeats_per_ring_rev"] == 6 and f["ring_eccentric_repeats_per_ring_rev"] == 1
        assert f["period_ratio_wg_vs_ring_eccentric"] == 6
        assert f["ring_profile_local_maxima_per_ring_rev"] == 12
        assert f["combined_repeats_per_ring_rev"] == 1
    assert d["facts"]["exact"]["combined_half_wg_rev_correlation"] == quoted(0.95, 2)
    assert d["facts"]["linear"]["combined_half_wg_rev_correlation"] == quoted(0.97, 2)
    assert d["ranking"]["paper"]["by_max_abs"] == ["ring_profile", "rod_eccentricity", "wg_profile",
                                                    "ring_eccentricity", "wg_eccentricity", "rod_length"]
    assert d["ranking"]["exact"]["by_max_abs"] == ["ring_profile", "wg_profile", "ring_eccentricity",
                                                    "wg_eccentricity", "rod_length", "rod_eccentricity"]


@pytest.mark.parametrize("group, exact_arcsec", [("wg_eccentricity", 0.36), ("ring_eccentricity", 0.80)])
def test_eccentricities_cancel_to_first_order_in_the_ot2_weighted_drive(group, exact_arcsec):
    # the page's figures were measured with MODEL.md sect. 7's OT^2 weighting (kept in combine_teeth for
    # that comparison); the elastic loaded drive of sect. 9 is pinned in tests/test_load.py
    from swingdrive.te.api import per_tooth_te, ring_revolution
    from swingdrive.te.combine import combine_teeth

    phi, teeth = ring_revolution(D), np.arange(D.movable_teeth)
    p2p = {}
    for model in ("linear", "exact"):
        per, valid, state = per_tooth_te(D, paper_errors(D, group), phi, teeth, model)
        te, ok, _ = combine_teeth(per, state, valid, "loaded")
        p2p[model] = float(np.ptp(te[ok])) * ARCSEC_PER_RAD
    # round-off: the page quotes 3e-13 and 5e-13 arcsec; any real first-order term would be > 1e-3
    assert p2p["linear"] < 1e-11
    assert p2p["exact"] == quoted(exact_arcsec, 2)


def test_rigid_drives_with_zero_backlash_jam():
    res = monte_carlo(D, None, samples=2000, seed=1, step_deg=2.0, combine="rigid")
    assert np.mean(res.jam) == quoted(0.999, 3)  # "99.9 % of 2000 random assemblies"


def test_linear_converges_to_exact_with_the_quoted_slopes():
    ver = verify(D)  # `swingdrive verify`: 1e-4 .. 1e-1 mm, 1 deg steps, the elastic loaded drive at 20 N·m
    slopes = np.array(list(ver.slopes.values()))
    assert slopes.min() == quoted(1.93, 2) and slopes.max() == quoted(2.03, 2)  # "1.93-2.03"


def test_every_toml_example_of_the_docs_reads_and_the_tolerance_example_is_a_valid_config():
    """A user copies these blocks: each must be valid TOML, and the [tolerances] example a valid table."""
    import re

    import tomllib

    from swingdrive.config import loads_config

    for path in sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]:
        for k, block in enumerate(re.findall(r"```toml\n(.*?)```", path.read_text(), flags=re.S)):
            try:
                tomllib.loads(block)
            except tomllib.TOMLDecodeError as exc:
                raise AssertionError(f"{path.name}, TOML block {k}: {exc}") from None
    text = (ROOT / "docs" / "tolerance.md").read_text()
    block = next(b for b in re.findall(r"```toml\n(.*?)```", text, flags=re.S) if b.lstrip().startswith("[tolerances]"))
    loads_config(block).tolerance_spec()  # parses and lays out for the paper's drive


def test_the_chunk_rows_help_states_the_reader_default():
    from swingdrive.cli.main import build_parser
    from swingdrive.rig.sources import DEFAULT_CHUNK_ROWS

    def sub(parser, name):
        action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        return action.choices[name]

    helps = [a.help for a in sub(sub(build_parser(), "rig"), "analyze")._actions if "--chunk-rows" in a.option_strings]
    assert helps == [f"rows read per chunk (default {DEFAULT_CHUNK_ROWS})"]
