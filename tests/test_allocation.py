"""Tolerance allocation: exact answer for one group, cost response, verified yield, bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from swingdrive.analysis.allocation import VERIFY_CONFIDENCE, allocate, calibration_margin
from swingdrive.analysis.tolerance import monte_carlo
from swingdrive.cli.main import main
from swingdrive.config import tolerances_from_table
from swingdrive.design import Design
from swingdrive.exceptions import ConfigError

D = Design()
ARCSEC = math.pi / 180 / 3600
FAST = dict(samples=1000, verify_samples=4000, step_deg=4.0)  # coarse grid and small samples: a test, not a study


def test_one_group_has_the_homogeneous_closed_form():
    """With one toleranced group, TE peak-to-peak scales with t: the answer is t0 * spec / q_Y(t0)."""
    spec = tolerances_from_table({"ring_profile": {"tolerance": 0.006}}, D)
    res = allocate(D, spec, spec_rad=30 * ARCSEC, yield_target=0.9, **FAST)
    assert res.design_yield == 0.9 + res.margin  # calibrated above the target by the margin
    cal = monte_carlo(D, spec, samples=4000, seed=1, step_deg=4.0, orders=())  # the calibration sample
    expect = 0.006 * 30 * ARCSEC / np.quantile(cal.peak_to_peak, res.design_yield)
    assert res.tolerances["ring_profile"] == pytest.approx(expect, rel=1e-9)  # exact up to round-off
    assert res.success and res.converged
    assert res.verified_yield >= 0.9  # the fresh verification meets the target


def test_allocation_meets_yield_and_responds_to_costs():
    tab = {"rod_length": {"tolerance": 0.006}, "ring_profile": {"tolerance": 0.006},
           "rod_eccentricity": {"tolerance": 0.006}}
    base = allocate(D, tolerances_from_table(tab, D), spec_rad=40 * ARCSEC, yield_target=0.9, **FAST)
    assert base.success and base.cost < base.initial_cost * 10
    # yield on the optimisation sample (1000 assemblies, binomial SD 0.0095) is the design yield within 3 SD
    assert base.predicted_yield == pytest.approx(base.design_yield, abs=0.03)
    again = monte_carlo(D, base.spec, samples=4000, seed=99, step_deg=4.0, orders=())
    # an independent check of the tolerances found: the design yield (0.913) within 3 binomial SDs (0.014)
    assert np.mean(again.peak_to_peak <= 40 * ARCSEC) == pytest.approx(base.design_yield, abs=0.014)
    assert base.converged and "SLSQP converged" in base.message
    dear = allocate(D, tolerances_from_table(tab, D), spec_rad=40 * ARCSEC, yield_target=0.9, costs={"ring_profile": 10.0}, **FAST)
    # a dearer ring profile gets a looser tolerance and the others tighten to pay for it
    assert dear.tolerances["ring_profile"] > 1.2 * base.tolerances["ring_profile"]
    assert dear.tolerances["rod_length"] < base.tolerances["rod_length"]
    # the optimum beats the starting ratios scaled onto the spec (the homogeneous start)
    assert base.cost <= _scaled_start_cost(tab) * (1 + 1e-6)


def _scaled_start_cost(tab):
    spec = tolerances_from_table(tab, D)
    cal = monte_carlo(D, spec, samples=4000, seed=1, step_deg=4.0, orders=())
    s = 40 * ARCSEC / np.quantile(cal.peak_to_peak, 0.9 + calibration_margin(0.9, 4000, 4000))
    return 3 / (0.006 * s)


def test_calibration_margin_makes_the_verification_pass_with_its_confidence():
    """What the margin is for, checked by simulation rather than by its formula: tolerances calibrated so
    that a sample of n_cal assemblies shows the yield y + margin have a true yield that a fresh sample of
    n_verify assemblies then finds at or above y with probability VERIFY_CONFIDENCE (0.975). The
    simulation draws both sample yields as binomials about the same true yield; 200 000 pairs give the
    pass rate to +-0.0007 (2 SD), and the binomial's discreteness shifts it by about as much: 0.004."""
    rng = np.random.default_rng(0)
    for y, n_cal, n_ver in ((0.9, 4000, 4000), (0.95, 4000, 20000), (0.99, 20000, 20000)):
        m = calibration_margin(y, n_cal, n_ver)
        # the true yield is unknown; the calibration sample sees y + m, so the truth is y + m - (cal. error)
        cal_err = rng.binomial(n_cal, y, 200_000) / n_cal - y
        ver_err = rng.binomial(n_ver, y, 200_000) / n_ver - y
        passed = np.mean(y + m - cal_err + ver_err >= y)
        assert passed == pytest.approx(VERIFY_CONFIDENCE, abs=0.004), (y, n_cal, n_ver)
        # without the margin the verification fails about half of the time (what the margin prevents;
        # ties of the two binomial counts, ~2 %, tip it slightly above one half)
        assert np.mean(y - cal_err + ver_err >= y) == pytest.approx(0.5, abs=0.03), (y, n_cal, n_ver)


@pytest.mark.parametrize("seed", range(6))
def test_verified_yield_meets_the_target_across_seeds(seed):
    """With the calibration margin the fresh verification meets the target with ~97.5 % probability
    per seed; calibrated to the bare target it falls short about half of the time. Six seeds all
    meeting it: 0.975^6 = 86 % with the margin, 0.5^6 = 1.6 % without (what this test detects)."""
    tab = {"rod_length": {"tolerance": 0.006}, "ring_profile": {"tolerance": 0.006},
           "rod_eccentricity": {"tolerance": 0.006}}
    res = allocate(D, tolerances_from_table(tab, D), spec_rad=40 * ARCSEC, yield_target=0.9, seed=seed, **FAST)
    assert VERIFY_CONFIDENCE == 0.975
    assert res.success and res.verified_yield >= 0.9
    assert res.converged, res.message  # the noise-matched ftol lets SLSQP converge


def test_too_few_verification_samples_for_the_yield_is_an_error():
    # y = 0.9999, n = 4000: the margin 0.00044 would put the design yield above 1 - 1/n
    with pytest.raises(ConfigError, match=r"verify_samples=4000: too few to verify yield=0.9999 with 97.5 % "
                                          r"confidence .* use at least about 95778"):
        allocate(D, None, spec_rad=60 * ARCSEC, yield_target=0.9999, **FAST)


def test_infeasible_budget_is_reported_not_hidden():
    res = allocate(D, None, spec_rad=0.01 * ARCSEC, yield_target=0.9, bounds_factor=2.0, **FAST)
    assert not res.success and "cannot be met within bounds_factor=2" in res.message
    assert all(v == pytest.approx(0.003) for v in res.tolerances.values())  # all at the tight bound t0/2


@pytest.mark.parametrize("kw, match", [
    ({"yield_target": 1.0}, r"yield=1.0: must lie strictly between 0 and 1"),
    ({"yield_target": 0.0}, r"yield=0.0: must lie strictly between 0 and 1"),
    ({"spec_rad": 0.0}, r"spec=0 rad: the peak-to-peak TE budget must be positive"),
    ({"bounds_factor": 1.0}, r"bounds_factor=1: must be greater than 1"),
    ({"costs": {"ring_gear": 2.0}}, r"costs: 'ring_gear' is not a toleranced group"),
    ({"costs": {"rod_length": -2.0}}, r"costs\[rod_length\]=-2: must not be negative"),
    ({"samples": 0}, r"samples=0: must be an integer >= 1"),
])
def test_bad_allocation_arguments(kw, match):
    args = {"spec_rad": 30 * ARCSEC, "yield_target": 0.9, **FAST, **kw}
    with pytest.raises(ConfigError, match=match):
        allocate(D, None, **args)


def test_cli_allocate(capsys):
    rc = main(["allocate", "--spec-arcsec", "40", "--yield", "0.9", "--samples", "800", "--verify-samples", "2000",
               "--step-deg", "6", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["success"]
    assert set(out["tolerances_mm"]) == {"wg_eccentricity", "wg_profile", "rod_eccentricity", "rod_length",
                                         "ring_eccentricity", "ring_profile"}
    assert out["cost"] == pytest.approx(sum(1 / t for t in out["tolerances_mm"].values()), rel=1e-9)
    assert main(["allocate", "--spec-arcsec", "40", "--yield", "95"]) == 2
    err = capsys.readouterr().err
    assert "yield=95.0: must lie strictly between 0 and 1" in err and err.count("\n") == 1


def test_groups_without_influence_are_released_to_their_bound_and_named():
    """In the loaded paper drive the eccentricities cancel to first order (docs/model.md): the
    optimiser lets them go to the loosest allowed tolerance and the result names them."""
    tab = {"ring_profile": {"tolerance": 0.006}, "wg_eccentricity": {"tolerance": 0.006}}
    res = allocate(D, tolerances_from_table(tab, D), spec_rad=40 * ARCSEC, yield_target=0.9, **FAST)
    assert res.at_upper_bound == ["wg_eccentricity"]
    assert res.to_dict()["at_upper_bound"] == ["wg_eccentricity"]


# --- lost motion as the metric (issue 9) ---------------------------------------------------------

LM_TAB = {"rod_length": {"tolerance": 0.004}, "ring_profile": {"tolerance": 0.004},
          "wg_eccentricity": {"tolerance": 0.004}}
LM_FAST = dict(samples=300, verify_samples=2000, positions=12)  # 12 WG positions, small samples: a test, not a study


def test_lost_motion_allocation_meets_its_yield_and_a_tighter_budget_costs_more():
    from swingdrive.analysis.load_tolerance import load_monte_carlo
    from swingdrive.load import LoadSpec

    load = LoadSpec(rated_torque=100.0)
    res = {}
    for budget in (0.35, 0.28):  # arcmin; the 90 % quantile at the drawing's 4 um is ~0.54 (measured, module docstring)
        r = allocate(D, tolerances_from_table(LM_TAB, D), metric="lost_motion", spec_lost_motion_arcmin=budget, yield_target=0.9, load=load,
                     seed=0, **LM_FAST)
        assert r.success and r.metric == "lost_motion"
        lo, hi = r.verified_ci
        # the fresh verification meets the target within its 95 % Wilson interval
        assert hi >= 0.9 and lo <= r.verified_yield <= hi
        # and it is the lost-motion yield of those tolerances on those fresh assemblies
        check = load_monte_carlo(D, r.spec, samples=2000, seed=2, load=load, positions=12,
                                 spec_lost_motion_arcmin=budget)
        assert r.verified_yield == pytest.approx(check.lost_motion_yield, abs=0)
        assert r.to_dict()["spec_lost_motion_arcmin"] == budget and r.to_dict()["spec_arcsec"] is None
        res[budget] = r
    assert res[0.28].cost > res[0.35].cost  # a tighter budget needs tighter (dearer) tolerances


@pytest.mark.parametrize("kw, match", [
    ({"metric": "lost_motion"}, r"spec_lost_motion_arcmin: required"),
    ({"metric": "lost_motion", "spec_lost_motion_arcmin": -1.0}, r"spec_lost_motion_arcmin=-1 arcmin: must not be negative"),
    ({"metric": "lost_motion", "spec_lost_motion_arcmin": 0.0}, r"spec_lost_motion_arcmin=0: the lost-motion budget must be positive"),
    ({"metric": "lost_motion", "spec_lost_motion_arcmin": 0.3, "spec_rad": 1e-4}, r"spec_rad: a TE budget is not used"),
    ({"spec_lost_motion_arcmin": 0.3}, r"spec_lost_motion_arcmin: a lost-motion budget needs metric='lost_motion'"),
    ({"metric": "backlash", "spec_lost_motion_arcmin": 0.3}, r"metric"),
])
def test_bad_lost_motion_allocation_arguments(kw, match):
    with pytest.raises(ConfigError, match=match):
        allocate(D, tolerances_from_table(LM_TAB, D), yield_target=0.9, **LM_FAST, **kw)


def test_cli_allocate_lost_motion(capsys, tmp_path):
    cfg = tmp_path / "d.toml"
    cfg.write_text("[tolerances]\nrod_length = {tolerance = 0.004}\nring_profile = {tolerance = 0.004}\n"
                   "[load]\nrated_torque = 100\n")
    rc = main(["allocate", str(cfg), "--spec-lost-motion-arcmin", "0.3", "--yield", "0.9", "--samples", "300",
               "--verify-samples", "2000", "--positions", "12", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["success"] and out["metric"] == "lost_motion"
    assert set(out["tolerances_mm"]) == {"rod_length", "ring_profile"}
    assert out["verified_yield_ci"][1] >= 0.9
    for argv, what in ((["--spec-lost-motion-arcmin", "0"], "--spec-lost-motion-arcmin"),
                       (["--spec-lost-motion-arcmin", "nan"], "--spec-lost-motion-arcmin"),
                       (["--spec-lost-motion-arcmin", "0.3", "--spec-arcsec", "40"], "--spec-arcsec / --spec-lost-motion-arcmin"),
                       ([], "--spec-arcsec / --spec-lost-motion-arcmin"),
                       (["--spec-lost-motion-arcmin", "0.3", "--positions", "0"], "--positions")):
        try:  # argparse type errors exit 2 via SystemExit, domain errors return 2
            rc = main(["allocate", str(cfg), "--yield", "0.9", *argv])
        except SystemExit as exc:
            rc = exc.code
        assert rc == 2
        err = capsys.readouterr().err
        assert what in err and err.count("\n") == 1, err
