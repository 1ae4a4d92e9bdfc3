"""Tolerances of the loaded drive (issue 9, item 4): per-assembly datasheet figures of built drives."""

import json

import numpy as np
import pytest

from swingdrive.analysis.load_tolerance import load_monte_carlo
from swingdrive.analysis.tolerance import draw_assemblies
from swingdrive.cli.main import main
from swingdrive.config import tolerances_from_table
from swingdrive.design import Design
from swingdrive.load import LoadSpec, datasheet, datasheet_positions, solve_load
from swingdrive.load.solver import RAD_PER_ARCSEC
from swingdrive.te.errors import ErrorSet

D = Design()
POS = 12
SPEC = tolerances_from_table({"rod_length": {"tolerance": 0.004}, "ring_profile": {"tolerance": 0.004},
                              "wg_eccentricity": {"tolerance": 0.004}}, D)


def _assembly(spec, seed, i):
    z = draw_assemblies(spec, seed, 0, 256)[i] * spec.scale()
    return ErrorSet.from_vector(D, z, spec.wg_orders)


def test_each_assembly_has_the_datasheet_figures_of_its_own_drive():
    load = LoadSpec(rated_torque=100.0)
    r = load_monte_carlo(D, SPEC, samples=40, seed=3, load=load, positions=POS, spec_lost_motion_arcmin=1.0)
    phi = datasheet_positions(D, POS)
    for i in (0, 17, 39):
        e = _assembly(SPEC, 3, i)
        ds = datasheet(D, load, e, "linear", wg_angle=phi, n_torque=5, te_wg_angle=phi)
        # the same equilibrium from the same first-order gaps: agreement to the solver's tolerance
        assert r.lost_motion_arcmin[i] == pytest.approx(ds.lost_motion_arcmin, rel=1e-7, abs=1e-9)
        assert r.backlash_arcmin[i] == pytest.approx(ds.backlash_arcmin, rel=1e-7, abs=1e-9)
        assert r.preload_N[i] == pytest.approx(ds.preload_N, rel=1e-7, abs=1e-6)
        if r.resolved[i]:  # solved exactly: the error part of the loaded TE of that drive
            zero = solve_load(D, load, phi, [load.torque]).dtheta[:, 0]
            exact = (solve_load(D, load, phi, [load.torque], e, "linear").dtheta[:, 0] - zero) / RAD_PER_ARCSEC
            assert r.loaded_te_p2p_arcsec[i] == pytest.approx(np.ptp(exact), rel=1e-7, abs=1e-9)
    assert r.lost_motion_yield == pytest.approx(np.mean(r.lost_motion_arcmin <= 1.0))


def test_loaded_set_changes_are_detected_and_tiny_tolerances_need_no_exact_solve():
    tiny = tolerances_from_table({"rod_length": {"tolerance": 1e-6}, "ring_profile": {"tolerance": 1e-6}}, D)
    r = load_monte_carlo(D, tiny, samples=64, seed=1, positions=POS)
    assert r.exact_resolves == 0  # 1 nm errors against ~1 um contact deflections: no tooth changes side
    # ... and then the linearised loaded TE is the drive's to second order (1e-3 of the figure)
    e = _assembly(tiny, 1, 5)
    phi = datasheet_positions(D, POS)
    zero = solve_load(D, LoadSpec(), phi, [20.0]).dtheta[:, 0]
    exact = (solve_load(D, LoadSpec(), phi, [20.0], e, "linear").dtheta[:, 0] - zero) / RAD_PER_ARCSEC
    assert r.loaded_te_p2p_arcsec[5] == pytest.approx(np.ptp(exact), rel=1e-3)
    big = load_monte_carlo(D, SPEC, samples=16, seed=1, positions=POS)
    assert big.exact_resolves > 0  # 4 um tolerances open contacts at 20 N·m (docs/load.md)


def test_cli_tolerance_reports_lost_motion_yield(capsys, tmp_path):
    cfg = tmp_path / "d.toml"
    cfg.write_text("[tolerances]\nrod_length = {tolerance = 0.003}\n[load]\nrated_torque = 100\n")
    rc = main(["tolerance", str(cfg), "--samples", "256", "--seed", "2", "--step-deg", "6", "--spec-lost-motion-arcmin",
               "0.5", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    lo = out["loaded"]
    assert lo["samples"] == 256 and 0.0 <= lo["lost_motion_yield"] <= 1.0 and lo["rated_torque_Nm"] == 100.0
    assert lo["lost_motion_arcmin"]["p50"] <= lo["lost_motion_arcmin"]["p99"]
    assert "exact_resolves" in lo
    rc = main(["tolerance", str(cfg), "--samples", "256", "--step-deg", "6", "--loaded"])
    assert rc == 0 and "lost motion [arcmin]" in capsys.readouterr().out


def test_sobol_indices_of_lost_motion():
    """Lost motion as the Sobol metric: the indices of an untoleranced-looking group vanish and the
    first-order indices sum to at most ~1 (SALib estimates; N = 64 gives CIs of ~0.1-0.2)."""
    from swingdrive.analysis.sensitivity import sobol_indices

    spec = tolerances_from_table({"rod_length": {"tolerance": 0.004}, "ring_eccentricity": {"tolerance": 1e-7}}, D)
    res = sobol_indices(D, spec, samples=64, seed=1, metric="lost_motion", resamples=20)
    d = res.to_dict()
    assert d["metric"] == "lost_motion" and d["std_arcmin"] > 0
    by = {i["group"]: i for i in d["indices"]}
    # 0.1 nm of ring eccentricity cannot move a lost motion that 4 um rod errors spread over ~0.1 arcmin
    assert by["ring_eccentricity"]["ST"] < 0.05 and by["rod_length"]["ST"] > 0.8


@pytest.mark.parametrize("law", ["hertz", "linear"])
def test_warm_started_figures_reproduce_the_cold_started_solves(law):
    """The fast path (warm start from the error-free tangent state, zero-torque solve only where the
    drive is preloaded) must give the same figures as the first version's cold-started solves."""
    from swingdrive.analysis.load_tolerance import LoadedEvaluator

    load = LoadSpec(rated_torque=100.0) if law == "hertz" else LoadSpec(rated_torque=100.0, contact_law="linear",
                                                                         contact_stiffness=2e5)
    ev = LoadedEvaluator(D, SPEC, load=load, positions=POS)
    z = draw_assemblies(SPEC, 5, 0, 64) * SPEC.scale()
    cold, warm = ev.figures(z, warm=False), ev.figures(z)
    assert np.array_equal(cold["resolved"], warm["resolved"])
    assert 0 < warm["resolved"].sum()  # the exact re-solve is exercised
    assert (warm["pre"] > 0).any() and (warm["bl"] > 0).any()  # both preloaded and free drives are exercised
    # both solve the same strictly monotone balance to a relative residual of 1e-13: agreement to
    # round-off of the figures (1e-9 relative leaves room for the division by a tangent stiffness)
    for k, unit_abs in (("lm", 1e-10), ("bl", 0.0), ("pre", 1e-6), ("p2p", 1e-9), ("mean", 1e-9)):
        np.testing.assert_allclose(warm[k], cold[k], rtol=1e-9, atol=unit_abs, err_msg=k)


def test_a_structure_in_series_leaves_the_error_part_of_the_loaded_te_unchanged():
    """The housing and shafts (``structure_stiffness``) are in series with the teeth and carry the output
    torque whatever the errors: they add the same wind-up ``T / K_s`` to every assembly, which the error-free
    reference removes. The error part of the loaded TE (mean and ripple per assembly) is therefore exactly
    that of the rigid structure, while the lost motion and rigidity see the softer drive."""
    spec = tolerances_from_table({"rod_length": {"tolerance": 0.002}, "ring_eccentricity": {"tolerance": 0.002}}, D)
    stiff = load_monte_carlo(D, spec, samples=24, seed=2, load=LoadSpec(torque=20.0), positions=12)
    soft = load_monte_carlo(D, spec, samples=24, seed=2, load=LoadSpec(torque=20.0, structure_stiffness=50.0), positions=12)
    # same assemblies, same tooth solution: equal up to round-off of the subtraction (~1e-12 arcsec)
    np.testing.assert_allclose(soft.loaded_te_mean_arcsec, stiff.loaded_te_mean_arcsec, rtol=0, atol=1e-9)
    np.testing.assert_allclose(soft.loaded_te_p2p_arcsec, stiff.loaded_te_p2p_arcsec, rtol=0, atol=1e-9)
    # the lost motion sees the structure: its wind-up over -3 % .. +3 % T_R, 0.06 T_R / K_s, on every assembly,
    # as the datasheet of the error-free drive has it
    extra = 0.06 * stiff.rated_torque_Nm / 50.0
    np.testing.assert_allclose(soft.lost_motion_arcmin - stiff.lost_motion_arcmin, extra, rtol=1e-9)
    ds = datasheet(D, LoadSpec(torque=20.0, structure_stiffness=50.0), wg_angle=datasheet_positions(D, 12), n_torque=5)
    ds0 = datasheet(D, LoadSpec(torque=20.0), wg_angle=datasheet_positions(D, 12), n_torque=5)
    assert ds.lost_motion_arcmin - ds0.lost_motion_arcmin == pytest.approx(extra, rel=1e-6)
    assert soft.info["error_free_lost_motion_arcmin"] == pytest.approx(ds.lost_motion_arcmin, rel=1e-6)
