"""Sensitivity: the paper's one-at-a-time ranking and Sobol group indices (closed-form additive case)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from swingdrive.analysis.sensitivity import one_at_a_time, sobol_indices
from swingdrive.cli.main import main
from swingdrive.config import tolerances_from_table
from swingdrive.design import Design
from swingdrive.exceptions import ConfigError
from swingdrive.te import influence_matrix, paper_errors, transmission_error

D = Design()
PHI0 = np.radians([37.0])  # mid-stroke: every driving tooth valid


def test_oat_splits_the_errors_into_groups_that_add_up_to_the_whole():
    """The paper model is linear in the errors, so the one-at-a-time curves must add up to the TE of all
    errors together: a group left out, counted twice or given another group's errors would break the
    sum. The ranking is by max |TE|, largest first, and the figures scale with the errors."""
    res = one_at_a_time(D, step_deg=2.0)
    assert sorted(res.groups) == sorted(["wg_eccentricity", "wg_profile", "rod_eccentricity", "rod_length",
                                         "ring_eccentricity", "ring_profile"])
    assert np.all(np.diff(res.max_abs) <= 0)  # ranked, largest first
    whole = transmission_error(D, paper_errors(D), model="paper", combine="single", step_deg=2.0)
    parts = sum(res.curves[g].te for g in res.groups)
    # superposition of a linear model: exact up to round-off relative to the TE scale
    assert np.abs(parts - whole.te).max() <= 1e-12 * np.abs(whole.te).max()
    for g, m, p in zip(res.groups, res.max_abs, res.peak_to_peak):  # the figures are those of the curves
        curve = res.curves[g].te[res.curves[g].valid]
        assert m == np.abs(curve).max() and p == curve.max() - curve.min()
    doubled = one_at_a_time(D, paper_errors(D).scaled(2.0), step_deg=2.0)
    assert doubled.groups == res.groups
    np.testing.assert_allclose(doubled.max_abs, 2.0 * res.max_abs, rtol=1e-12)  # linear: twice the errors, twice the TE


def test_sobol_group_indices_of_an_additive_model_match_the_closed_form():
    """TE at one angle is linear: sum over groups of independent terms, so S1_k = ST_k = V_k / V."""
    spec = tolerances_from_table({
        "rod_length": {"tolerance": 0.006, "distribution": "normal"},
        "ring_profile": {"tolerance": 0.006, "distribution": "uniform"},
        "rod_eccentricity": {"tolerance": 0.006},
        "wg_profile": {"tolerance": 0.006, "distribution": "uniform"},
    }, D)
    c = influence_matrix(D, PHI0, combine="loaded").coeffs[0]
    var_of = {"normal": lambda t: (t / 3) ** 2, "uniform": lambda t: t * t / 3, "disc": lambda t: t * t / 4}
    v = {}
    for it in spec.items:
        cols = it.columns.ravel()
        v[it.group] = v.get(it.group, 0.0) + var_of[it.law](it.tolerance) * float(np.sum(c[cols] ** 2))
    total = sum(v.values())
    res = sobol_indices(D, spec, samples=4096, seed=1, metric="mean", wg_angle=PHI0, resamples=100)
    assert res.variance == pytest.approx(total, rel=0.05)  # sample variance of 24k runs: a few %
    for g, s1, c1, st, ct in zip(res.groups, res.S1, res.S1_conf, res.ST, res.ST_conf):
        exact = v[g] / total
        # Saltelli estimators at N = 4096: errors ~0.02; allow the CI or 0.03, whichever is larger
        assert s1 == pytest.approx(exact, abs=max(1.5 * c1, 0.03)), g
        assert st == pytest.approx(exact, abs=max(1.5 * ct, 0.03)), g
    assert sum(res.S1) == pytest.approx(1.0, abs=0.05)  # additive: the first-order indices add to one


def test_sobol_on_peak_to_peak_finds_interactions_and_is_reproducible():
    a = sobol_indices(D, None, samples=256, seed=2, step_deg=4.0, resamples=50)
    b = sobol_indices(D, None, samples=256, seed=2, step_deg=4.0, resamples=50)
    assert np.array_equal(a.S1, b.S1) and np.array_equal(a.ST, b.ST)  # seeded: same numbers
    d = dict(zip(a.groups, a.ST))
    # loaded, double wave: the OT^2-weighted mean over diametrically paired teeth cancels WG and ring
    # eccentricity exactly (regression of a property of the linear model, not a tolerance)
    assert d["wg_eccentricity"] < 1e-12 and d["ring_eccentricity"] < 1e-12
    assert max(d, key=d.get) == "ring_profile"
    # peak-to-peak is a max minus a min: the total indices add to more than one (interactions)
    assert sum(a.ST) > 1.05


@pytest.mark.parametrize("kw, match", [
    ({"samples": 500}, r"samples=500: must be a power of 2"),
    ({"metric": "p2p"}, r"metric='p2p': choose one of peak_to_peak, max_abs, rms, mean"),
    ({"confidence": 1.0}, r"confidence=1.0: must lie strictly between 0 and 1"),
    ({"tolerances": tolerances_from_table({"rod_length": {"tolerance": 0.01}}, D)}, r"need at least two toleranced error groups"),
    ({"tolerances": {"rod_length": {"tolerance": 0.01}}}, r"tolerances=dict: give a ToleranceSpec"),
])
def test_bad_sobol_arguments(kw, match):
    with pytest.raises(ConfigError, match=match):
        sobol_indices(D, **{"samples": 64, **kw})


def test_cli_sensitivity_json(capsys, tmp_path):
    assert main(["sensitivity", "--method", "oat", "--json", "--step-deg", "4"]) == 0
    oat = json.loads(capsys.readouterr().out)
    assert oat["method"] == "oat" and len(oat["ranking"]) == 6
    png = tmp_path / "s.png"
    assert main(["sensitivity", "--method", "sobol", "--samples", "64", "--step-deg", "6", "--json",
                 "--plot", str(png)]) == 0
    sob = json.loads(capsys.readouterr().out)
    assert {i["group"] for i in sob["indices"]} == set(oat_g["group"] for oat_g in oat["ranking"])
    assert all(math.isfinite(i["ST"]) for i in sob["indices"])
    assert png.stat().st_size > 1000
    assert main(["sensitivity", "--method", "sobol", "--samples", "100"]) == 2
    err = capsys.readouterr().err
    assert "samples=100: must be a power of 2" in err and err.count("\n") == 1
