"""Truth tests of the three TE models (Wei 2020, sects 3-4; MODEL.md sects 5-7)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from swingdrive import PAPER_DESIGN, Design
from swingdrive.load import LoadSpec
from swingdrive.te import (
    ERROR_GROUPS,
    ErrorSet,
    WGProfileError,
    influence_matrix,
    paper_errors,
    transmission_error,
)
from swingdrive.te.api import per_tooth_te
from swingdrive.te.first_order import first_order_coefficients

D = PAPER_DESIGN
PHI = np.radians(np.arange(0.0, 360.0 * 6, 2.0))  # one ring revolution, 2 deg WG steps
TEETH = np.arange(D.movable_teeth)
NO_LOAD = LoadSpec(torque=0.0)  # the loaded combination at zero torque: errors alone move the ring


@pytest.mark.parametrize("model", ["paper", "linear", "exact"])
@pytest.mark.parametrize("combine", ["single", "rigid", "loaded"])
def test_zero_errors_give_zero_te(model, combine):
    # loaded: the zero-load limit (at a torque the TE is the elastic wind-up, tests/test_load.py)
    res = transmission_error(D, ErrorSet.zero(D), PHI, model=model, combine=combine, load=NO_LOAD)
    assert res.valid.mean() > 0.8  # most points are outside the dwell masks
    # exact: Newton on the nominal geometry stops at round-off, ~1e-14 rad
    assert np.abs(res.te).max() < 1e-12
    assert not res.jam.any()


@pytest.mark.parametrize("model", ["paper", "linear"])
def test_first_order_models_are_linear_in_the_errors(model):
    e1 = paper_errors(D, "wg_eccentricity")
    e2 = paper_errors(D, "rod_length")
    both = replace(e1, rod_length=e2.rod_length)
    t1 = per_tooth_te(D, e1, PHI, TEETH, model)[0]
    t2 = per_tooth_te(D, e2, PHI, TEETH, model)[0]
    t12 = per_tooth_te(D, both, PHI, TEETH, model)[0]
    t1x3 = per_tooth_te(D, e1.scaled(3.0), PHI, TEETH, model)[0]
    scale = np.abs(t12).max()
    assert np.abs(t12 - (t1 + t2)).max() <= 1e-12 * scale  # superposition, exact up to round-off
    assert np.abs(t1x3 - 3.0 * t1).max() <= 1e-12 * scale


@pytest.mark.parametrize("group", list(ERROR_GROUPS))
def test_exact_converges_to_linear_with_slope_two(group):
    """|exact - linear| falls as the square of the error size (MODEL.md sect. 6)."""
    base = paper_errors(D, group)
    sizes = np.array([1e-4, 1e-3, 1e-2])  # mm; above ~1e-2 mm higher orders start to show
    diffs = []
    for s in sizes:
        e = base.scaled(s / 0.006)
        ex, vx, _ = per_tooth_te(D, e, PHI, TEETH, "exact")
        li, vl, _ = per_tooth_te(D, e, PHI, TEETH, "linear")
        both = vx & vl
        diffs.append(np.abs(ex - li)[both].max())
    slope = np.polyfit(np.log(sizes), np.log(diffs), 1)[0]
    # slope 2 up to the curvature of the third-order term over two decades (measured 2.00-2.13)
    assert 1.9 < slope < 2.25, (group, diffs)
    # and at 1e-4 mm the second-order part stays below 1% of the TE: first order dominates even at
    # the dwell-mask edge, where 1/OT amplifies the nonlinearity most (measured 0.1% for ring_profile)
    li = per_tooth_te(D, base.scaled(1e-4 / 0.006), PHI, TEETH, "linear")[0]
    assert diffs[0] < 1e-2 * np.abs(li).max()


def test_uniform_pitch_error_rotates_the_ring_as_a_whole():
    """Every ring space turned back by the same arc P: the ring leads by exactly P / rho_p at every
    point of every tooth, lift and return (the limit case of Wei 2020, eq. 14)."""
    p = 0.01  # mm
    e = replace(ErrorSet.zero(D), ring_pitch=np.full(D.ring_teeth, p))
    expected = p / D.pitch_radius
    for model in ("exact", "linear"):
        te, valid, _ = per_tooth_te(D, e, PHI, TEETH, model)
        # exact: a rigid rotation is reproduced to the Newton tolerance (1e-13 rad)
        assert np.abs(te[valid] - expected).max() < 1e-12, model
    for combine in ("rigid", "loaded"):
        res = transmission_error(D, e, PHI, model="exact", combine=combine, load=NO_LOAD)
        assert np.abs(res.te[res.valid] - expected).max() < 1e-12
        assert not res.jam.any()  # a rigid rotation keeps every tooth in contact


def test_constant_wg_profile_error_matches_paper_case_at_mid_lift():
    """A constant normal deviation w of the WG: at mid-lift (u = pi/2) every model gives
    w |O2V| / (|O2U| |OT|) to first order (Wei 2020, eqs 25-27 with dE_H = w)."""
    w = 1e-3  # mm
    e = replace(ErrorSet.zero(D), wg_profile=WGProfileError(constant=w))
    phi = np.array([math.pi / 4.0])  # tooth 0 at u = Zh * phi = pi / 2
    c = first_order_coefficients(D, phi, [0], "paper")
    st = c.state
    expected = w * abs(st.O2V[0, 0]) / (abs(st.O2U[0, 0]) * abs(st.OT[0, 0]))
    for model in ("paper", "linear", "exact"):
        te = per_tooth_te(D, e, phi, [0], model)[0][0, 0]
        # exact differs by the second-order term, ~ (w / 6 mm) * TE ~ 2e-4 relative at w = 1e-3 mm
        assert te == pytest.approx(expected, rel=1e-3), model


def test_every_tooth_runs_the_same_law():
    """Errors that are the same for every tooth (WG profile constant, uniform rod length, ring form)
    give tooth j at WG angle phi the TE of tooth 0 at phi - alpha_j (MODEL.md sect. 2)."""
    e = replace(ErrorSet.zero(D), wg_profile=WGProfileError(constant=0.004), rod_length=np.full(D.movable_teeth, 0.003),
                ring_form=0.002)
    for j in (1, 3, 7):
        a = D.pivot_angles[j]
        t_j = per_tooth_te(D, e, PHI, [j], "exact")
        t_0 = per_tooth_te(D, e, PHI - a, [0], "exact")
        ok = t_j[1][:, 0] & t_0[1][:, 0]
        assert np.abs(t_j[0][ok, 0] - t_0[0][ok, 0]).max() < 1e-12  # Newton tolerance


def test_ring_eccentricity_turns_with_the_ring():
    """Ring eccentricity is fixed in the ring: the TE of the loaded drive repeats once per ring turn,
    WG eccentricity once per WG turn (Wei 2020, sect. 5: period ratio i = 6)."""
    from swingdrive.te.study import repeats_per_revolution

    for group, repeats in (("ring_eccentricity", 1), ("wg_eccentricity", 6)):
        res = transmission_error(D, paper_errors(D, group), PHI, model="exact", combine="single")
        assert repeats_per_revolution(res.te, res.valid) == repeats


def test_linear_and_paper_differ_where_the_printed_signs_are_wrong():
    """The printed eq. (25) adds the swing-rod projections with the WG sign; the linearised contact
    subtracts them, and the exact solution sides with the linear model."""
    e = paper_errors(D, "rod_length")
    ex, vx, _ = per_tooth_te(D, e, PHI, [0], "exact")
    li, vl, _ = per_tooth_te(D, e, PHI, [0], "linear")
    pa, vp, _ = per_tooth_te(D, e, PHI, [0], "paper")
    ok = vx & vl & vp
    err_lin = np.abs(ex - li)[ok].max()
    err_pap = np.abs(ex - pa)[ok].max()
    assert err_lin < 0.01 * np.abs(ex[ok]).max()  # second order at 0.006 mm: ~1e-4 relative
    assert err_pap > 3.0 * np.abs(ex[ok]).max()  # the printed model is off by more than the TE itself


def test_influence_matrix_equals_direct_evaluation():
    rng = np.random.default_rng(7)
    for model in ("paper", "linear"):
        inf = influence_matrix(D, PHI, model=model, combine="single", wg_orders=(2, 3))
        vec = rng.normal(0.0, 0.003, size=len(inf.names))
        e = ErrorSet.from_vector(D, vec, wg_orders=(2, 3))
        np.testing.assert_allclose(e.to_vector((2, 3)), vec, atol=1e-15)  # round trip
        direct = transmission_error(D, e, PHI, model=model, combine="single")
        # same arithmetic in another order: agreement to round-off relative to the TE scale
        assert np.abs(inf.coeffs @ vec - direct.te).max() <= 1e-12 * np.abs(direct.te).max()


@pytest.mark.parametrize("law", ["hertz", "linear"])
def test_loaded_influence_matrix_is_the_tangent_of_the_elastic_equilibrium(law):
    """MODEL.md sect. 9: the loaded TE is nonlinear in the errors (contacts that open, Hertz law);
    the influence matrix is its tangent at the error-free equilibrium, so the remainder of
    ``offset + coeffs @ params`` falls as the square of the error size."""
    load = LoadSpec(contact_law=law, contact_stiffness=2e5 if law == "linear" else None)
    rng = np.random.default_rng(7)
    phi = PHI[::5]
    inf = influence_matrix(D, phi, model="linear", combine="loaded", wg_orders=(2,), load=load)
    base = rng.normal(0.0, 1.0, size=len(inf.names))
    rest = []
    sizes = (1e-6, 1e-5)  # mm: small enough that no tooth changes between loaded and unloaded
    for size in sizes:
        vec = base * size
        direct = transmission_error(D, ErrorSet.from_vector(D, vec, wg_orders=(2,)), phi, model="linear",
                                    combine="loaded", load=load)
        rest.append(np.abs(inf.offset + inf.coeffs @ vec - direct.te).max())
        first = np.abs(inf.coeffs @ vec).max()
        assert rest[-1] < 0.02 * first, (size, rest[-1], first)
    if law == "hertz":  # second-order remainder: 10x the errors, ~100x the remainder (>= 30x)
        assert rest[1] / rest[0] > 30
    else:  # linear springs and an unchanged loaded set: the equilibrium is linear in the gaps
        assert rest[1] < 1e-9 * np.abs(inf.coeffs @ (base * sizes[1])).max()


def test_rigid_combination_jams_on_interference_and_not_on_backlash():
    """Longer rods push every roller into the ring: no ring position satisfies lift and return teeth
    (a jam). Shorter rods leave backlash: the lift teeth drive, nothing jams."""
    longer = replace(ErrorSet.zero(D), rod_length=np.full(D.movable_teeth, 0.005) * np.r_[1, 0, 0, 0, 0, 1, 0, 0, 0, 0])
    shorter = replace(ErrorSet.zero(D), wg_profile=WGProfileError(constant=-0.005))
    interference = replace(ErrorSet.zero(D), wg_profile=WGProfileError(constant=0.005))
    r_short = transmission_error(D, shorter, PHI, model="exact", combine="rigid")
    r_int = transmission_error(D, interference, PHI, model="exact", combine="rigid")
    assert not r_short.jam.any()
    assert r_int.jam[r_int.valid].all()
    r_long = transmission_error(D, longer, PHI, model="linear", combine="rigid")
    assert r_long.valid.all()


def test_opposite_ring_rotation_is_supported():
    d = Design(ring_teeth=8, waves=2, ring_rotation="opposite", distribution_radius=48.0, rod_length=12.0)
    assert d.movable_teeth == 10
    e = replace(ErrorSet.zero(d), ring_pitch=np.full(d.ring_teeth, 0.01))
    res = transmission_error(d, e, model="exact", combine="loaded", step_deg=2.0, load=NO_LOAD)
    # TE is signed so that positive = output leads in its own direction of rotation
    assert np.abs(res.te[res.valid] - 0.01 / d.pitch_radius).max() < 1e-12
    z = transmission_error(d, paper_errors(d).scaled(1e-3), model="exact", combine="single", step_deg=2.0)
    li = transmission_error(d, paper_errors(d).scaled(1e-3), model="linear", combine="single", step_deg=2.0)
    ok = z.valid & li.valid
    assert np.abs(z.te - li.te)[ok].max() < 1e-3 * np.abs(li.te[ok]).max()  # converged first order


def test_exact_reports_wedged_rollers_instead_of_hiding_them():
    """With material added (paper's errors), a roller near the end of its lift meets the root of the
    ring space, where turning the ring cannot relieve it: no contact exists. Those tooth-points are
    counted and left out; without errors there are none."""
    none = transmission_error(D, ErrorSet.zero(D), PHI, model="exact", combine="loaded")
    assert none.info["unsolved_tooth_points"] == 0
    # the band is narrow (about 0.1 deg of WG angle per tooth and dwell): a fine grid is needed to see it
    res = transmission_error(D, paper_errors(D), model="exact", combine="loaded", step_deg=0.25)
    n = res.info["unsolved_tooth_points"]
    assert 0 < n < 0.01 * res.per_tooth.size  # measured 0.13 % of the tooth-points at 0.1 deg steps
    assert res.valid.all()  # other teeth still drive at every WG angle
