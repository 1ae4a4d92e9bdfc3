"""Kinematics of the ideal drive: contact geometry, moment arms, instantaneous ratios.

Truth tests: i_H * i_K = s i off the dwell points (Wei 2020, eqs (23)-(24); MODEL.md sect. 4), i_H
against its closed form 1/(Zh A m'(u)) (equal normal velocities at the WG contact), the normals
against finite-difference relative velocities, and the signs of the moment arms from power flow.
"""

import numpy as np
import pytest

from swingdrive.design import Design
from swingdrive.geometry import actual_profile, rotate
from swingdrive.kinematics import is_lift, mesh_state, tooth_phase
from swingdrive.motion import motion_law

DESIGNS = {
    "paper": {},
    "cycloidal": dict(motion_law="cycloidal"),
    "quintic": dict(motion_law="quintic"),
    "opposite": dict(ring_rotation="opposite"),
    "three-wave": dict(ring_teeth=21, waves=3, distribution_radius=60.0, rod_length=14.0, base_radius=50.0, roller_radius=4.0, swing_coefficient=0.1),
    "one-wave": dict(ring_teeth=9, waves=1, distribution_radius=50.0, rod_length=15.0, base_radius=42.0, roller_radius=5.0, swing_coefficient=0.2),
    "hooked-ring": dict(ring_teeth=32, waves=1, distribution_radius=177.1997113048746, rod_length=53.62779645034733,
                        roller_radius=0.5526231750371942, swing_coefficient=0.15596333602095344, motion_law="cycloidal",
                        base_radius=131.3983927603822),
}
PHI = np.linspace(0.0, 2.0 * np.pi, 361)  # includes exact dwell points (u = 0, pi, ...) for tooth 0


@pytest.fixture(params=list(DESIGNS), ids=list(DESIGNS))
def design(request):
    return Design(**DESIGNS[request.param])


def test_ratio_product_equals_the_drive_ratio(design):
    # Wei 2020, eqs (23)-(24): i_H i_K = omega_H / omega_K = s i at every non-dwell point, every tooth.
    # Rounding: the arms carry ~1e-14 mm absolute error, so near a dwell point the relative error
    # of the product is ~1e-14 / min(|OR|, |OT|); the tolerance allows that.
    s = mesh_state(design, PHI)
    ok = ~s.dwell
    assert ok.sum() > 0.9 * ok.size
    prod = (s.i_H * s.i_K)[ok]
    tol = 1e-10 + 1e-13 / np.minimum(np.abs(s.OR), np.abs(s.OT))[ok]
    assert np.all(np.abs(prod / design.signed_ratio - 1.0) < tol)


def test_opposite_rotation_gives_minus_i():
    s = mesh_state(Design(ring_rotation="opposite"), PHI)
    np.testing.assert_allclose((s.i_H * s.i_K)[~s.dwell], -6.0, rtol=1e-9)


def test_first_stage_ratio_matches_the_closed_form(design):
    # omega_B = d beta/dt = A m'(u) du/dt = Zh A m'(u) omega_H, hence i_H = omega_H / omega_B =
    # 1 / (Zh A m'(u)): independent of the contact geometry that gives O2U / OR. Same rounding
    # allowance as above near the dwell points (OR -> 0, i_H -> inf).
    s = mesh_state(design, PHI)
    _, dm, _ = motion_law(s.phase, design.motion_law)
    ok = ~s.dwell
    expected = 1.0 / (design.waves * design.swing_coefficient * dm[ok])
    tol = 1e-10 + 1e-13 / np.abs(s.OR[ok])
    assert np.all(np.abs(s.i_H[ok] / expected - 1.0) < tol)


def test_dwell_points_are_flagged_and_ratios_undefined():
    # MODEL.md sect. 4: at u = 0 and pi the normals pass through the axis, the arms OR, OT vanish.
    d = Design()
    s = mesh_state(d, np.array([0.0, np.pi / 2, np.pi / 4]), [0])  # u = 0, pi (dwell), pi/2 (mid-lift)
    assert list(s.dwell[:, 0]) == [True, True, False]
    assert np.isnan(s.i_H[0, 0]) and np.isnan(s.i_K[1, 0]) and np.isfinite(s.i_H[2, 0])
    assert abs(s.OR[0, 0]) < 1e-12 and abs(s.OT[0, 0]) < 1e-12


def test_contact_geometry_identities(design):
    # Definitions of MODEL.md sect. 2 and 4: |O2 O1| = l, |O O1|^2 = rc^2 + l^2 - 2 rc l cos beta,
    # unit normals, M = O1 - r n_H, N = O1 + r n_K, |O O2| = rc.
    s = mesh_state(design, PHI[::7])
    rc, l, r = design.distribution_radius, design.rod_length, design.roller_radius
    np.testing.assert_allclose(np.linalg.norm(s.O1 - s.O2, axis=-1), l, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(s.O2, axis=-1), rc, rtol=1e-12)
    np.testing.assert_allclose(np.sum(s.O1**2, -1), rc**2 + l**2 - 2 * rc * l * np.cos(s.beta), rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(s.n_H, axis=-1), 1.0, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(s.n_K, axis=-1), 1.0, rtol=1e-12)
    np.testing.assert_allclose(s.M, s.O1 - r * s.n_H, atol=1e-12)
    np.testing.assert_allclose(s.N, s.O1 + r * s.n_K, atol=1e-12)


def test_normals_are_perpendicular_to_the_relative_motion(design):
    # Independent of the analytic tangents: move the WG by +-h, take the pin's position in each
    # member's body frame by central differences; the contact normal (in that frame) is
    # perpendicular to that relative velocity. Difference error ~h^2 => cosine below 1e-6.
    phi = np.linspace(0.013, 2 * np.pi - 0.013, 37)
    h = 1e-6
    s0 = mesh_state(design, phi)
    for member, normal in (("wg", s0.n_H), ("ring", s0.n_K)):
        rate = 1.0 if member == "wg" else 1.0 / design.signed_ratio
        body = lambda p, rate=rate: rotate(mesh_state(design, p).O1, -rate * p[:, None])  # noqa: E731
        v = (body(phi + h) - body(phi - h)) / (2 * h)
        n_body = rotate(normal, -rate * phi[:, None])
        cos = np.sum(v * n_body, -1) / np.linalg.norm(v, axis=-1)
        assert np.abs(cos).max() < 1e-6, member


def test_moment_arm_signs_follow_the_power_flow(design):
    # The WG pushes the roller along n_H; the reaction torque on the WG is -F * OR, so the input
    # does positive work (lift, the tooth is driven out) iff OR > 0, and the tooth retreats in the
    # return interval (OR < 0). The roller pushes the ring along n_K with torque F * OT on a ring
    # turning at s * omega_H / i: the ring is driven in the lift iff s * OT > 0.
    s = mesh_state(design, PHI)
    lift, ret = s.lift & ~s.dwell, ~s.lift & ~s.dwell
    assert np.all(s.OR[lift] > 0) and np.all(s.OR[ret] < 0)
    assert np.all(design.direction * s.OT[lift] > 0) and np.all(design.direction * s.OT[ret] < 0)


def test_every_tooth_runs_the_same_law_shifted():
    # MODEL.md sect. 2: tooth j at WG angle phi is tooth 0 at phase u_j, rotated by alpha_j.
    d = Design()
    phi = np.linspace(0, 2 * np.pi, 50)
    s = mesh_state(d, phi)
    u = tooth_phase(d, phi, np.arange(d.movable_teeth))
    for j in (3, 7):
        s0 = mesh_state(d, u[:, j] / d.waves, [0])
        np.testing.assert_allclose(s.O1[:, j], rotate(s0.O1[:, 0], d.pivot_angles[j]), atol=1e-10)
        np.testing.assert_allclose(s.OT[:, j], s0.OT[:, 0], atol=1e-10)
    assert np.array_equal(s.lift, is_lift(u))


def test_pressure_angles_match_their_definition():
    # A pressure angle is the angle between the contact normal and the velocity of the driven point.
    # Independent of the normals mesh_state computes: the normal is taken perpendicular to the
    # finite-difference tangent of the sampled actual profile (an offset curve shares the pitch
    # curve's normal), the velocities by finite differences of the motion. Ring mesh: the ring point
    # at N turns with the ring about O; WG mesh: the pin O1 swings about its pivot. Central
    # differences with h = 1e-5 rad: truncation ~h^2 ~ 1e-10, round-off ~1e-16 mm / 1e-5 ~ 1e-11; 1e-8 on
    # the cosines leaves a margin. 90 deg at the dwell (radial normal), well below during the lift.
    # Paper drive values: regression, not truth (63.27 deg best over the lift; WG at most 17.66 deg).
    d = Design()
    u = np.linspace(0.01, np.pi - 0.01, 181)  # lift; away from the dwell ends, where the velocity of O1 vanishes
    phi = u / d.waves
    s = mesh_state(d, phi, [0])
    h = 1e-5
    eta = phi / d.signed_ratio  # ring angle
    for member, point, body_angle, velocity, angle in (
        ("ring", s.N[:, 0], eta, None, s.pressure_angle_ring[:, 0]),
        ("wg", s.M[:, 0], phi, (mesh_state(d, phi + h, [0]).O1[:, 0] - mesh_state(d, phi - h, [0]).O1[:, 0]) / (2 * h),
         s.pressure_angle_wg[:, 0]),
    ):
        tangent = (actual_profile(d, u + h, member) - actual_profile(d, u - h, member)) / (2 * h)
        tangent = rotate(tangent, body_angle)  # body frame -> fixed frame
        normal = np.stack([-tangent[:, 1], tangent[:, 0]], -1)
        # the profile point found from the tooth phase is the contact point mesh_state reports
        np.testing.assert_allclose(rotate(actual_profile(d, u, member), body_angle), point, atol=1e-9)
        if velocity is None:  # the ring's material point at N, turning with the ring: d/dphi Rot(eta) N_body
            n_body = rotate(point, -body_angle)
            velocity = (rotate(n_body, body_angle + h / d.signed_ratio) - rotate(n_body, body_angle - h / d.signed_ratio)) / (2 * h)
        cos = np.abs(np.sum(normal * velocity, -1)) / (np.linalg.norm(normal, axis=-1) * np.linalg.norm(velocity, axis=-1))
        np.testing.assert_allclose(np.cos(angle), cos, atol=1e-8, err_msg=member)
    s = mesh_state(d, np.linspace(0, np.pi, 721) / d.waves, [0])
    assert np.degrees(s.pressure_angle_ring[0, 0]) == pytest.approx(90.0, abs=1e-6)
    assert np.degrees(s.pressure_angle_ring.min()) == pytest.approx(63.27, abs=0.01)
    assert np.degrees(s.pressure_angle_wg.max()) == pytest.approx(17.66, abs=0.01)
