"""Geometry of the drive: pitch curves, actual profiles, curvature, undercut.

Truth tests: closure and repetition of the pitch curves (MODEL.md sect. 4), the analytic
derivatives against finite differences, the roller touching both actual profiles at every phase
(distance from the roller centre to the whole, densely sampled and locally refined profile equals
``r``, and no part of a profile comes nearer: no interference), the side of each profile, and the
paper's numbers of MODEL.md sect. 3 (ring tooth tip radius ~8 mm, undercut limit of A ~0.23).
"""

import math

import numpy as np
import pytest
from matplotlib.path import Path
from scipy.optimize import minimize_scalar
from scipy.spatial import cKDTree

from swingdrive.design import Design
from swingdrive.geometry import (
    actual_profile,
    member_rate,
    outward_curvature,
    pitch_curve,
    profile_checks,
    profile_curvature,
    rotate,
    undercut_limit,
)
from swingdrive.kinematics import mesh_state

# A ring with hooked teeth: its pitch curve's polar angle runs backwards on part of the return
# (many ring teeth, large rod), yet it is free of undercut. The original normal orientation ("away
# from the axis") put the ring contact on the wrong side there (bug fixed with pitch_normal).
HOOKED = dict(
    ring_teeth=32, waves=1, distribution_radius=177.1997113048746, rod_length=53.62779645034733,
    roller_radius=0.5526231750371942, swing_coefficient=0.15596333602095344, motion_law="cycloidal",
    base_radius=131.3983927603822,
)

DESIGNS = {
    "paper": {},
    "cycloidal": dict(motion_law="cycloidal"),
    "quintic": dict(motion_law="quintic"),
    "opposite": dict(ring_rotation="opposite"),
    "three-wave": dict(ring_teeth=21, waves=3, distribution_radius=60.0, rod_length=14.0, base_radius=50.0, roller_radius=4.0, swing_coefficient=0.1),
    "hooked": HOOKED,
}


@pytest.fixture(params=list(DESIGNS), ids=list(DESIGNS))
def design(request):
    return Design(**DESIGNS[request.param])


def test_pitch_curves_close_and_repeat(design):
    # MODEL.md sect. 4: Q(u + 2pi) = Rot(-2pi/Zh) Q(u), P(u + 2pi) = Rot(-2pi s/Zk) P(u); after Zh
    # (resp. Zk) cycles the curve closes. Exact up to rounding of the trigonometry (1e-9 mm).
    u = np.linspace(0.0, 2.0 * np.pi, 97)
    for member, teeth in (("wg", design.waves), ("ring", design.ring_teeth)):
        c = member_rate(design, member)
        base = pitch_curve(design, u, member)[0]
        shifted = pitch_curve(design, u + 2.0 * np.pi, member)[0]
        np.testing.assert_allclose(shifted, rotate(base, -2.0 * np.pi * c), atol=1e-9)
        closed = pitch_curve(design, u + 2.0 * np.pi * teeth, member)[0]
        np.testing.assert_allclose(closed, base, atol=1e-9)


def test_pitch_curve_derivatives_match_finite_differences(design):
    # Central differences with h = 1e-5 rad have truncation error ~h^2 |C'''| ~ 1e-8 mm per rad and
    # rounding ~1e-16 * 50 mm / h ~ 1e-9: tolerance 1e-6 relative to the curve size.
    # Away from u = 0, pi: there the mirrored laws' third derivative jumps, which spoils the
    # central difference of C'' (not C'' itself).
    u = np.linspace(0.05, 2.0 * np.pi - 0.05, 41)
    u = u[np.abs(np.mod(u, np.pi)) > 0.02]
    h = 1e-5
    for member in ("wg", "ring"):
        c0, d1, d2 = pitch_curve(design, u, member)
        cp, dp, _ = pitch_curve(design, u + h, member)
        cm, dm, _ = pitch_curve(design, u - h, member)
        scale = np.abs(c0).max()
        np.testing.assert_allclose(d1, (cp - cm) / (2 * h), atol=1e-6 * scale)
        np.testing.assert_allclose(d2, (dp - dm) / (2 * h), atol=1e-6 * scale)


def test_profile_curvature_matches_the_sampled_offset_curve(design):
    # Independent: curvature of the actual profile from finite differences of its points,
    # kappa = (x'y'' - y'x'') / |x'|^3 with the sign of the outward side. h = 1e-4 rad gives ~1e-6
    # relative accuracy on kappa for these mm-sized curves, except within h of u = pi, where the
    # mirrored laws' third derivative jumps and the second difference picks up ~h * jump.
    u = np.linspace(0.1, 2.0 * np.pi - 0.1, 29)
    u = u[np.abs(u - np.pi) > 0.01]
    h = 1e-4
    assert not profile_checks(design).undercut  # every design of DESIGNS is free of undercut (no looped offset)
    for member in ("wg", "ring"):
        p0, pp, pm = (actual_profile(design, u + s, member) for s in (0.0, h, -h))
        d1, d2 = (pp - pm) / (2 * h), (pp - 2 * p0 + pm) / h**2
        k_ccw = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.linalg.norm(d1, axis=-1) ** 3
        # The curve runs clockwise for member_rate > 0, where a right turn (k_ccw < 0) bends toward
        # the axis, i.e. negative outward curvature; counter-clockwise the other way round.
        expected = np.sign(member_rate(design, member)) * k_ccw
        np.testing.assert_allclose(profile_curvature(design, u, member), expected, rtol=1e-4, atol=1e-7)


def test_paper_ring_tip_radius_and_undercut_limit():
    # MODEL.md sect. 3: with the paper's dimensions and the harmonic law the ring pitch curve's
    # radius of curvature on its offset side is about 8 mm (r = 6 mm), and undercut starts near A = 0.23.
    d = Design()
    checks = profile_checks(d)
    assert checks.ring_min_curvature_radius_mm == pytest.approx(7.98, abs=0.01)
    # sampling has converged: 8x the samples moves it by less than 1e-4 mm
    assert profile_checks(d, samples=8 * 2048).ring_min_curvature_radius_mm == pytest.approx(checks.ring_min_curvature_radius_mm, abs=1e-4)
    assert checks.ring_undercut_margin_mm == pytest.approx(1.98, abs=0.01)
    limit = undercut_limit(d)
    assert 0.225 < limit < 0.235
    # the limit is where the radius crosses r: just below free, just above undercut
    assert not profile_checks(Design(swing_coefficient=limit - 1e-3)).ring_undercut
    assert profile_checks(Design(swing_coefficient=limit + 1e-3)).ring_undercut
    # the WG never undercuts for the paper's proportions
    assert undercut_limit(d, "wg") == math.inf


@pytest.mark.parametrize("law", ["cycloidal", "quintic"])
def test_other_laws_free_of_undercut_at_paper_A(law):
    # MODEL.md sect. 3: the cycloidal and quintic laws are also free of undercut at A = 0.18.
    checks = profile_checks(Design(motion_law=law))
    assert not checks.undercut
    assert 6.0 < checks.ring_min_curvature_radius_mm < 8.0  # sharper than harmonic (faster lift in the middle)


def _distance_to_curve(point, design, member, u_dense, tree, pts):
    """Distance from ``point`` to the member's actual profile: nearest dense sample, then refined on u."""
    _, k = tree.query(point)
    du = u_dense[1] - u_dense[0]
    f = lambda s: np.linalg.norm(actual_profile(design, np.array([s]), member)[0] - point)  # noqa: E731
    res = minimize_scalar(f, bounds=(u_dense[k] - 2 * du, u_dense[k] + 2 * du), method="bounded", options={"xatol": 1e-12})
    return res.fun


def test_roller_touches_both_actual_profiles_at_every_phase(design):
    # Conjugacy: in each member's body frame the roller centre O1 lies at exactly r from the whole
    # actual profile (every lobe / tooth space, not just the one it is meshing with). A smaller
    # distance would be interference, a larger one backlash. Refinement on u makes the distance
    # exact to ~1e-9 mm; 1e-7 mm allows for the bounded minimiser's tolerance.
    assert not profile_checks(design).undercut  # an undercut profile loops; DESIGNS has none
    phi = np.linspace(0.0, 2.0 * np.pi / design.waves, 23)  # one tooth cycle; all teeth cover all phases
    state = mesh_state(design, phi)
    r = design.roller_radius
    for member, cycles in (("wg", design.waves), ("ring", design.ring_teeth)):
        u_dense = np.linspace(0.0, 2.0 * np.pi * cycles, 3000 * cycles, endpoint=False)
        pts = actual_profile(design, u_dense, member)
        tree = cKDTree(pts)
        body_angle = phi if member == "wg" else phi / design.signed_ratio
        o1_body = rotate(state.O1, -body_angle[:, None])
        teeth = range(0, design.movable_teeth, max(1, design.movable_teeth // 5))
        for k in range(0, phi.size, 2):
            for j in teeth:
                dist = _distance_to_curve(o1_body[k, j], design, member, u_dense, tree, pts)
                assert dist == pytest.approx(r, abs=1e-7), (member, k, j)


def test_contact_points_lie_on_the_material_side(design):
    # The WG contact M is inside the WG pitch curve and the ring contact N outside the ring pitch
    # curve (the ring is an internal gear around the rollers), whatever the shape of the teeth.
    # This catches a normal oriented toward the wrong side, which the distance test cannot.
    phi = np.linspace(0.0, 2.0 * np.pi, 181)
    state = mesh_state(design, phi)
    for member, cycles, point, inside in (("wg", design.waves, state.M, True), ("ring", design.ring_teeth, state.N, False)):
        u = np.linspace(0.0, 2.0 * np.pi * cycles, 2000 * cycles, endpoint=False)
        polygon = Path(pitch_curve(design, u, member)[0])
        body_angle = phi if member == "wg" else phi / design.signed_ratio
        body = rotate(point, -body_angle[:, None]).reshape(-1, 2)
        assert np.all(polygon.contains_points(body) == inside), member


def test_hooked_ring_is_really_hooked_and_free_of_undercut():
    # The regression design above must keep exercising the case: the ring pitch curve's polar angle
    # is not monotonic (cross(P, P') changes sign) while no undercut occurs.
    d = Design(**HOOKED)
    u = np.linspace(0.0, 2.0 * np.pi, 4001)
    c, d1, _ = pitch_curve(d, u, "ring")
    cr = c[:, 0] * d1[:, 1] - c[:, 1] * d1[:, 0]
    assert cr.min() < 0.0 < cr.max()
    assert not profile_checks(d).undercut


def test_rod_clears_the_wave_generator_independently():
    # Paper drive: every point of rod 0 outside its roller stays outside the whole WG actual
    # profile over a revolution, checked with a polygon test on all lobes (independent of the
    # library's polar interpolation).
    d = Design()
    u = np.linspace(0.0, 2.0 * np.pi * d.waves, 4000 * d.waves, endpoint=False)
    wg = Path(actual_profile(d, u, "wg"))
    phi = np.linspace(0.0, 2.0 * np.pi, 720, endpoint=False)
    s = mesh_state(d, phi, [0])
    frac = np.linspace(0.0, 1.0 - d.roller_radius / d.rod_length, 16)
    pts = s.O2[:, 0, None, :] + frac[None, :, None] * (s.O1[:, 0, None, :] - s.O2[:, 0, None, :])
    body = rotate(pts, -phi[:, None])
    assert not wg.contains_points(body.reshape(-1, 2)).any()


def test_outward_curvature_matches_the_sampled_pitch_curve(design):
    # Independent of the analytic derivatives outward_curvature uses: the curvature of the pitch
    # curve's sampled points by central differences, kappa = (x'y'' - y'x'') / |x'|^3, with the sign of
    # the outward side (as for the actual profile above). Same step and accuracy (h = 1e-4 rad, ~1e-6
    # relative), away from u = pi where the mirrored laws' third derivative jumps.
    u = np.linspace(0.1, 2.0 * np.pi - 0.1, 29)
    u = u[np.abs(u - np.pi) > 0.01]
    h = 1e-4
    for member in ("wg", "ring"):
        p0, pp, pm = (pitch_curve(design, u + s, member)[0] for s in (0.0, h, -h))
        d1, d2 = (pp - pm) / (2 * h), (pp - 2 * p0 + pm) / h**2
        k_ccw = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.linalg.norm(d1, axis=-1) ** 3
        expected = np.sign(member_rate(design, member)) * k_ccw
        np.testing.assert_allclose(outward_curvature(design, u, member), expected, rtol=1e-4, atol=1e-7)


def test_paper_wg_pitch_curve_is_convex():
    # The WG pitch curve of the paper bends toward the axis everywhere (kappa < 0): a cam without a
    # hollow (a sign error of the outward normal would flip this).
    d = Design()
    kappa = outward_curvature(d, np.linspace(0, 2 * np.pi, 512), "wg")
    assert np.all(kappa < 0)
