"""The loaded drive (MODEL.md sect. 9): equilibrium identities, contact laws, datasheet figures."""

import dataclasses

import numpy as np
import pytest

from swingdrive.config import load_spec_from_table, loads_config
from swingdrive.design import Design
from swingdrive.exceptions import ConfigError
from swingdrive.geometry import actual_profile
from swingdrive.kinematics import mesh_state
from swingdrive.load import (
    LoadSpec,
    datasheet,
    datasheet_positions,
    hertz_line_contact,
    linear_gap,
    palmgren_approach,
    relative_radius,
    solve_load,
    torque_angle_curve,
    torque_capacity,
)
from swingdrive.load.solver import RAD_PER_ARCMIN, tooth_set
from swingdrive.load.spec import reduced_modulus
from swingdrive.te.api import transmission_error
from swingdrive.te.errors import ErrorSet, paper_errors

D = Design()
PHI = np.radians(np.arange(0.0, 36.0, 0.5))  # one mesh period of the paper's drive (2 pi / Zb)
TORQUES = np.array([-200.0, -20.0, -1.0, 1.0, 20.0, 200.0])
HERTZ = LoadSpec()
LINEAR = LoadSpec(contact_law="linear", contact_stiffness=2.0e5)


def _wg_offset(mm):
    """A uniform WG profile offset [mm] (+ = material added, oversize; - = undersize)."""
    z = ErrorSet.zero(D)
    return dataclasses.replace(z, wg_profile=dataclasses.replace(z.wg_profile, constant=mm))


# --- identities of the error-free drive ------------------------------------------------------------


@pytest.mark.parametrize("load", [HERTZ, LINEAR], ids=["hertz", "linear"])
def test_error_free_input_torque_times_ratio_is_output_torque(load):
    sol = solve_load(D, load, PHI, TORQUES)
    assert sol.converged.all()
    # each tooth has the ratio i exactly (i_H i_K = i), so the WG torque is T / i whatever the law;
    # 1e-9 relative: the rod balance and the moment arms are exact, round-off only
    np.testing.assert_allclose(sol.input_torque * D.ratio, np.broadcast_to(TORQUES, sol.dtheta.shape), rtol=1e-9)


@pytest.mark.parametrize("load", [HERTZ, LINEAR], ids=["hertz", "linear"])
def test_ring_forces_times_moment_arms_sum_to_the_torque(load):
    e = paper_errors(D).scaled(0.01)
    sol = solve_load(D, load, PHI, TORQUES, errors=e)
    torque = (sol.force_ring * sol.arm[:, None, :]).sum(-1) / 1000.0  # N·mm -> N·m
    np.testing.assert_allclose(torque, np.broadcast_to(TORQUES, torque.shape), rtol=1e-10, atol=1e-10)
    assert (sol.force_ring >= 0).all() and (sol.force_wg >= 0).all()  # contacts push, never pull


def test_linear_law_deviation_is_torque_over_summed_tooth_stiffness():
    k = LINEAR.contact_stiffness
    st = mesh_state(D, PHI)
    rho = st.O2V / st.O2U
    k_j = st.OT**2 / (1.0 / k + rho**2 / k)  # MODEL.md sect. 9 [N·mm/rad]
    sol = solve_load(D, LINEAR, PHI, TORQUES)
    for col, t in enumerate(TORQUES):
        carrying = st.OT > 0 if t > 0 else st.OT < 0
        expected = -1000.0 * t / np.where(carrying, k_j, 0.0).sum(axis=1)
        np.testing.assert_allclose(sol.dtheta[:, col], expected, rtol=1e-10)
        # and the tangent stiffness is that sum (N·m/rad)
        np.testing.assert_allclose(sol.stiffness[:, col], np.where(carrying, k_j, 0.0).sum(axis=1) / 1000.0, rtol=1e-10)


@pytest.mark.parametrize("load", [HERTZ, LINEAR], ids=["hertz", "linear"])
def test_forward_torque_loads_only_lift_teeth_and_reverse_only_return_teeth(load):
    sol = solve_load(D, load, PHI, [50.0, -50.0])
    ot = mesh_state(D, PHI).OT
    assert not (sol.loaded[:, 0] & (ot <= 0)).any()
    assert not (sol.loaded[:, 1] & (ot >= 0)).any()
    # and every tooth with a real moment arm on the right side takes part
    assert (sol.loaded[:, 0] == (ot > 1e-9)).all()


# --- contact mechanics ---------------------------------------------------------------------------


def test_hertz_pressure_and_half_width_of_two_cylinders():
    """Roller r = 6 mm on a cylinder of 40 mm (the WG base circle), 10 mm long, 1000 N, steel."""
    e_star = reduced_modulus(206.0, 0.3, 206.0, 0.3)  # 113 187 MPa
    assert e_star == pytest.approx(206e3 / (2 * (1 - 0.09)), rel=1e-12)
    r_rel = 1.0 / (1.0 / 6.0 + 1.0 / 40.0)
    p0, a = hertz_line_contact(1000.0, r_rel, 10.0, e_star)
    # closed forms, Johnson 1985 eqs 4.43-4.45, evaluated by hand: a = sqrt(4 P R / (pi b E*))
    assert a == pytest.approx(np.sqrt(4 * 1000.0 * r_rel / (np.pi * 10.0 * e_star)), rel=1e-12)
    assert a == pytest.approx(0.0766, abs=1e-4)  # mm: 4000 * 5.217 / (pi * 10 * 113187) = 5.87e-3 mm^2
    assert p0 == pytest.approx(831.0, abs=1.0)  # MPa: sqrt(1000 * 113187 / (pi * 10 * 5.217)) = 831
    # the elliptic pressure p0 sqrt(1 - x^2/a^2) over the band carries the load (independent of the formula)
    x = np.linspace(-a, a, 200_001)
    carried = np.trapezoid(p0 * np.sqrt(np.clip(1 - (x / a) ** 2, 0, None)), x) * 10.0
    assert carried == pytest.approx(1000.0, rel=1e-4)  # trapezoid error at the square-root ends ~1e-5


@pytest.mark.parametrize("member", ["wg", "ring"])
def test_relative_radius_matches_finite_difference_curvature_of_the_actual_profile(member):
    u = np.linspace(0.05, 2 * np.pi - 0.05, 400)
    h = 1e-4
    p = [actual_profile(D, u + k * h, member) for k in (-1, 0, 1)]
    d1 = (p[2] - p[0]) / (2 * h)
    d2 = (p[2] - 2 * p[1] + p[0]) / h**2
    signed = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.linalg.norm(d1, axis=1) ** 3
    # orientation: the WG profile runs so that a convex (toward the roller) lobe has curvature of the
    # sign of the base circle's; the ring's tip (convex toward the roller) bends away from the axis
    ref_sign = np.sign(signed[np.argmin(np.abs(u - np.pi))])  # mid-lift: WG convex, ring root concave
    kappa_conv = signed * ref_sign * (1 if member == "wg" else -1)
    expected = 1.0 / relative_radius(D, u, member) - 1.0 / D.roller_radius
    # central differences with h = 1e-4: truncation ~h^2 * |S''''| ~ 1e-7 relative, round-off ~1e-8/h^2
    np.testing.assert_allclose(kappa_conv, expected, rtol=1e-4, atol=1e-5)


def test_palmgren_law_reproduces_its_published_form():
    """Palmgren 1959 (Harris & Kotzalas 2007): c = 3.84e-5 Q^0.9 / l^0.8 [mm, N, mm], steel."""
    assert palmgren_approach(1000.0, 10.0) == pytest.approx(3.84e-5 * 1000.0**0.9 / 10.0**0.8, rel=1e-12)
    assert palmgren_approach(1000.0, 10.0) == pytest.approx(3.048e-3, rel=1e-3)  # 3.05 um at 1 kN over 10 mm
    assert palmgren_approach(2000.0, 10.0) / palmgren_approach(1000.0, 10.0) == pytest.approx(2**0.9, rel=1e-12)
    assert palmgren_approach(1000.0, 20.0) / palmgren_approach(1000.0, 10.0) == pytest.approx(2**-0.8, rel=1e-12)
    assert palmgren_approach(-5.0, 10.0) == 0.0  # no tension


# --- stiffness and the torque-angle curve ------------------------------------------------------


@pytest.mark.parametrize("load", [HERTZ, LINEAR, LoadSpec(structure_stiffness=200.0)], ids=["hertz", "linear", "structure"])
def test_tangent_stiffness_is_the_finite_difference_slope(load):
    e = paper_errors(D).scaled(0.05)
    t = np.array([5.0, 30.0, -30.0])
    h = 1e-3  # N·m: central difference error ~h^2 |d3 theta/dT3|, far below 1e-6 relative
    sol = solve_load(D, load, PHI[::6], np.concatenate([t - h, t, t + h]), errors=e)
    n = len(t)
    slope = -(2 * h) / (sol.dtheta[:, 2 * n:] - sol.dtheta[:, :n])  # N·m/rad
    np.testing.assert_allclose(sol.stiffness[:, n:2 * n], slope, rtol=1e-5)


def test_torque_angle_curve_is_monotone():
    for errors in (None, _wg_offset(-0.004), paper_errors(D).scaled(0.1)):
        c = torque_angle_curve(D, HERTZ, errors, rated_torque=100.0, n_torque=41)
        assert np.all(np.diff(c.torque_Nm) >= 0) and np.all(np.diff(c.angle_arcmin) >= -1e-12)
        assert c.torque_Nm[0] == -100.0 and c.torque_Nm[-1] == 100.0


def test_uniform_wg_undersize_gives_the_rigid_free_play_and_oversize_gives_preload():
    phi = PHI[::4]
    under = _wg_offset(-0.005)
    ds = datasheet(D, HERTZ, under, wg_angle=phi, n_torque=11, te_wg_angle=phi)
    rigid = transmission_error(D, under, phi, model="exact", combine="rigid")
    # rigid free play: returning teeth bound the ring from above, driving teeth from below
    pt, pv, lift = rigid.per_tooth, rigid.per_tooth_valid, mesh_state(D, phi).lift
    free = np.where(pv & ~lift, pt, np.inf).min(1) - np.where(pv & lift, pt, -np.inf).max(1)
    np.testing.assert_allclose(ds.position_backlash_arcmin, free / RAD_PER_ARCMIN, rtol=1e-9)
    assert ds.preload_N == 0.0 and (ds.position_backlash_arcmin > 0).all()
    over = datasheet(D, HERTZ, _wg_offset(+0.002), wg_angle=phi, n_torque=11, te_wg_angle=phi, )
    assert over.backlash_arcmin == 0.0 and (over.position_preload_N > 0).all()
    # a preloaded drive has no dead band: smaller lost motion than the error-free one
    assert over.lost_motion_arcmin < datasheet(D, HERTZ, wg_angle=phi, n_torque=11, te_wg_angle=phi).lost_motion_arcmin


def test_linear_gap_is_moment_arm_times_linear_te_where_that_is_defined():
    e = paper_errors(D)
    res = transmission_error(D, e, PHI, model="linear", combine="loaded")
    gap = linear_gap(D, e, mesh_state(D, PHI))
    ot = mesh_state(D, PHI).OT
    np.testing.assert_allclose(np.where(res.per_tooth_valid, gap, 0), np.where(res.per_tooth_valid, ot * res.per_tooth, 0),
                               atol=1e-15)  # the same algebra, round-off only


def test_capacity_is_where_the_peak_pressure_meets_the_allowable():
    phi = datasheet_positions(D)
    cap = torque_capacity(D, HERTZ)
    sol = solve_load(D, HERTZ, phi, [cap, 1.01 * cap])
    peak = np.maximum(sol.pressure_ring.max(-1), sol.pressure_wg.max(-1)).max(0)
    assert peak[0] == pytest.approx(HERTZ.allowable_pressure, rel=1e-9) and peak[1] > HERTZ.allowable_pressure
    # with errors the capacity comes from a bracketed search: same property to its tolerance
    e = _wg_offset(-0.003)
    cap_e = torque_capacity(D, HERTZ, e)
    sol = solve_load(D, HERTZ, phi, [cap_e, cap_e * (1 + 1e-6)], errors=e)
    peak = np.maximum(sol.pressure_ring.max(-1), sol.pressure_wg.max(-1)).max(0)
    assert peak[0] <= HERTZ.allowable_pressure < peak[1]


def test_paper_drive_datasheet_regression():
    """Regression, not truth: the error-free paper drive, Hertz law, steel, 10 mm face width, 1500 MPa.

    Values measured when the solver was written (docs/load.md); they pin the numbers, the
    identities above pin the physics.
    """
    ds = datasheet(D, HERTZ)
    assert ds.torque_capacity_Nm == pytest.approx(199.495, rel=1e-4)
    assert ds.rated_torque_Nm == ds.torque_capacity_Nm and ds.rated_torque_source == "torque_capacity"
    assert ds.lost_motion_arcmin == pytest.approx(0.22085, rel=1e-3)
    assert ds.rigidity_Nm_per_arcmin == pytest.approx(84.010, rel=1e-3)
    assert ds.backlash_arcmin == 0.0 and ds.preload_N == 0.0
    assert ds.loaded_te_windup_arcsec == pytest.approx(18.287, rel=1e-3)
    assert ds.loaded_te_ripple_arcsec == pytest.approx(1.802, rel=1e-2)
    assert (4, 6) == (ds.teeth_loaded.min(), ds.teeth_loaded.max())
    d = ds.to_dict()
    for key in ("rated_torque_Nm", "torque_capacity_Nm", "lost_motion_arcmin", "rigidity_Nm_per_arcmin",
                "backlash_arcmin", "preload_N", "loaded_te_mean_arcsec", "loaded_te_ripple_arcsec",
                "max_pressure_wg_MPa", "max_pressure_ring_MPa", "curve", "points", "load_sharing"):
        assert key in d
    np.testing.assert_allclose(ds.torque_share.sum(1), 1.0, rtol=1e-12)


def test_exact_and_linear_tooth_models_agree_for_small_errors():
    e = paper_errors(D).scaled(1e-3)
    a = solve_load(D, HERTZ, PHI, [20.0], errors=e, model="exact").dtheta
    b = solve_load(D, HERTZ, PHI, [20.0], errors=e, model="linear").dtheta
    z = solve_load(D, HERTZ, PHI, [20.0]).dtheta
    # the error effect (6 nm errors) differs between the models at second order only
    assert np.abs(a - b).max() < 1e-3 * np.abs(a - z).max() + 1e-12


# --- input checks ------------------------------------------------------------------------------


@pytest.mark.parametrize("text, message", [
    ("rated_torque = 0", r"\[load\].rated_torque=0 N·m: must be positive"),
    ("rated_torque = -5", r"\[load\].rated_torque=-5 N·m: must be positive"),
    ('contact_law = "linear"', r"\[load\].contact_stiffness: required with contact_law = 'linear'"),
    ("face_width = 0", r"\[load\].face_width=0 mm: must be positive"),
    ("torque = nan", r"\[load\].torque=nan: must be finite"),
    ("torqe = 3", r"unknown key 'torqe' \(did you mean 'torque'\?\)"),
    ('contact_law = "rigid"', r"\[load\].contact_law='rigid': choose one of hertz, linear"),
    ("youngs_modulus = {roller = 210, shaft = 1}", r"\[load\].youngs_modulus: unknown key 'shaft'"),
    ("poisson_ratio = 0.7", r"\[load\].poisson_ratio=0.7: must lie in \(-1, 0.5\)"),
    ("contact_stiffness = 1e5", r"only used with contact_law = 'linear'"),
])
def test_bad_load_table_names_key_value_and_rule(text, message):
    with pytest.raises(ConfigError, match=message):
        loads_config(f"[load]\n{text}\n")


def test_load_table_per_part_materials():
    spec = load_spec_from_table({"youngs_modulus": {"roller": 210.0}, "poisson_ratio": 0.29, "torque": -10})
    assert spec.modulus == {"roller": 210.0, "wg": 206.0, "ring": 206.0}
    assert spec.poisson == {"roller": 0.29, "wg": 0.29, "ring": 0.29}
    assert spec.e_star("ring") == pytest.approx(reduced_modulus(210.0, 0.29, 206.0, 0.29))
    assert loads_config("").load == LoadSpec()


def test_bad_solver_input():
    with pytest.raises(ConfigError, match="torque"):
        solve_load(D, HERTZ, PHI, [np.nan])
    with pytest.raises(ConfigError, match="model='fancy'"):
        tooth_set(D, HERTZ, PHI, model="fancy")


def test_ring_eccentricity_cancellation_needs_load():
    """docs/load.md: paired teeth cancel a ring eccentricity only while both stay in contact. At light
    load the tooth on the clearance side unloads and a once-per-ring-revolution TE survives; at 200 N·m
    the contacts are compressed by more than the 6 um offset and the cancellation largely returns."""
    from swingdrive.te.api import ring_revolution

    phi = ring_revolution(D, 2.0)
    e = paper_errors(D, "ring_eccentricity")
    single = transmission_error(D, e, phi, model="linear", combine="single").peak_to_peak()

    def added(t):
        load = LoadSpec(torque=t)
        r = transmission_error(D, e, phi, model="linear", combine="loaded", load=load)
        z = transmission_error(D, None, phi, model="linear", combine="loaded", load=load)
        return np.ptp(r.te - z.te)

    light, heavy = added(1.0), added(200.0)
    arcsec = np.radians(1 / 3600)
    assert 10 * arcsec < light < 0.1 * single  # measured 28.7" against 682" for one tooth
    assert heavy < 0.25 * light  # measured 4.0"


def test_unmasked_linear_coefficients_times_arm_are_the_linear_gap():
    """The gap tensor of the Monte Carlo (coefficients without the dwell mask, times OT) is linear_gap."""
    from swingdrive.te.first_order import first_order_coefficients

    rng = np.random.default_rng(4)
    vec = rng.normal(0, 0.003, size=len(ErrorSet.zero(D).to_vector((2,))))
    e = ErrorSet.from_vector(D, vec, (2,))
    c = first_order_coefficients(D, PHI, None, "linear", mask=False)
    gap = (c.state.OT[..., None] * c.matrix(D, (2,))) @ vec
    # the same algebra (round-off only); exactly at a dwell (OT = 0) the tensor gives 0: no torque there
    ok = np.abs(c.state.OT) > 1e-9
    np.testing.assert_allclose(np.where(ok, gap, 0.0), np.where(ok, linear_gap(D, e, c.state), 0.0), atol=1e-15)


def test_opposite_ring_rotation_balances_and_loads_the_lift_teeth():
    """ring_rotation = "opposite" (Zb = Zk + Zh): the forward sense of the ring is clockwise; with the
    arm OT_s = s OT the same identities hold (MODEL.md sect. 9: 'mind the sign')."""
    d = Design(ring_teeth=8, waves=2, ring_rotation="opposite", distribution_radius=48.0, rod_length=12.0)
    phi = np.radians(np.arange(0.0, 36.0, 3.0))
    sol = solve_load(d, HERTZ, phi, [20.0, -20.0])
    assert sol.converged.all()
    np.testing.assert_allclose(sol.input_torque * d.ratio, np.broadcast_to([20.0, -20.0], sol.dtheta.shape), rtol=1e-9)
    assert (sol.dtheta[:, 0] < 0).all() and (sol.dtheta[:, 1] > 0).all()  # wound up against the torque
    lift = mesh_state(d, phi).lift
    assert not (sol.loaded[:, 0] & ~lift).any() and not (sol.loaded[:, 1] & lift).any()
