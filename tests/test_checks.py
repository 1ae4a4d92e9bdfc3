"""Design rules as checks (swingdrive.checks): each verdict against a computation that does not use
the module's own path (tooth phases instead of moment arms, finite differences of the pitch curves
instead of the analytic normals), and the CLI's --json / --strict behaviour.
"""

import json
import math

import numpy as np
import pytest

from swingdrive.checks import NEAR_LOCKING_DEG, SELF_LOCKING_DEG, Check, design_checks, worst_status
from swingdrive.cli.main import main
from swingdrive.design import Design


def by_name(checks):
    return {c.name: c for c in checks}


def _angles(design, dense=200_000):
    """WG angles over one revolution: a dense grid plus every dwell instant ``Zh (phi - alpha_j) = k pi``."""
    zb, zh = design.movable_teeth, design.waves
    alpha = 2 * np.pi * np.arange(zb) / zb
    events = (alpha[:, None] + np.arange(2 * zh)[None, :] * np.pi / zh).ravel() % (2 * np.pi)
    return np.unique(np.concatenate([np.linspace(0, 2 * np.pi, dense, endpoint=False), events]))


def _phases(design, phi):
    """Cycle phase ``u mod 2 pi`` of every tooth (MODEL.md sect. 2), shape (n_phi, Zb)."""
    alpha = 2 * np.pi * np.arange(design.movable_teeth) / design.movable_teeth
    return np.mod(design.waves * (phi[:, None] - alpha[None, :]), 2 * np.pi)


def lift_count(design, phi):
    """Teeth strictly inside their lift interval (0, pi): MODEL.md sect. 9 says they carry forward torque."""
    u = _phases(design, phi)
    eps = 1e-9  # [rad] a tooth exactly at a dwell point carries nothing
    return ((u > eps) & (u < np.pi - eps)).sum(axis=1)


def return_count(design, phi):
    u = _phases(design, phi)
    eps = 1e-9
    return ((u > np.pi + eps) & (u < 2 * np.pi - eps)).sum(axis=1)


@pytest.mark.parametrize(
    "kw",
    [
        {},  # the paper's drive: Zb = 10, Zh = 2
        {"ring_teeth": 8, "ring_rotation": "opposite"},  # Zb = Zk + Zh = 10: the sign of OT flips with s
        {"ring_teeth": 5},  # Zb = 3
        {"ring_teeth": 3},  # Zb = 1: one movable tooth
    ],
)
def test_coverage_counts_teeth_in_lift_and_return(kw):
    design = Design(**kw)
    phi = _angles(design)
    checks = by_name(design_checks(design))
    fwd, rev = checks["contact coverage (forward torque)"], checks["contact coverage (reverse torque)"]
    # For either sense of the ring, forward torque is carried in the lift interval and reverse in the return
    # (MODEL.md sect. 9): counting phases gives the same minimum as the signs of the moment arms.
    assert fwd.value == lift_count(design, phi).min()
    assert rev.value == return_count(design, phi).min()


def test_one_movable_tooth_fails_coverage():
    """The 3-ring-teeth, 2-lobe drive (ratio 1.5): its one tooth is in lift half the time and in return the
    other half, so at no instant does any tooth carry both senses."""
    checks = by_name(design_checks(Design(ring_teeth=3, waves=2)))
    assert checks["contact coverage (forward torque)"].status == "fail"
    assert checks["contact coverage (reverse torque)"].status == "fail"
    assert checks["contact coverage (forward torque)"].value == 0
    assert worst_status(checks.values()) == "fail"


def test_three_teeth_warn_single_tooth_coverage():
    checks = by_name(design_checks(Design(ring_teeth=5)))
    assert checks["contact coverage (forward torque)"].status == "warn"
    assert checks["contact coverage (forward torque)"].value == 1


def test_paper_drive_passes_every_check():
    checks = design_checks(Design())
    assert [c.name for c in checks if c.status != "pass"] == []
    assert by_name(checks)["contact coverage (forward torque)"].value == 4  # 10 teeth, 2 lobes: 4 or 5 in lift


def _fd(f, u, h=1e-6):
    """Central difference of a curve ``f(u) -> (n, 2)``; truncation error ~h^2 ~1e-12, far below the tolerances."""
    return (f(u + h) - f(u - h)) / (2 * h)


def _pin(design, u):
    """Pin centre of tooth 0 (MODEL.md sect. 2) with the harmonic law, fixed frame."""
    beta = design.beta0 + design.swing_coefficient * (1 - np.cos(u))
    rc, l = design.distribution_radius, design.rod_length
    return np.stack([rc - l * np.cos(beta), -l * np.sin(beta)], -1)


def _rot(p, a):
    c, s = np.cos(a), np.sin(a)
    return np.stack([c * p[..., 0] - s * p[..., 1], s * p[..., 0] + c * p[..., 1]], -1)


def _outward(t, p):
    n = np.stack([-t[..., 1], t[..., 0]], -1) / np.linalg.norm(t, axis=-1, keepdims=True)
    return np.where((np.sum(n * p, -1) < 0)[..., None], -n, n)


def fd_pressure_angles(design, u):
    """Ring- and WG-stage pressure angles [deg] of tooth 0 at phases ``u``, from finite differences of the
    pitch curves in the body frames (valid where the pitch curves are star-shaped, as for these designs)."""
    s, zk, zh, r = design.direction, design.ring_teeth, design.waves, design.roller_radius
    ring = lambda v: _rot(_pin(design, v), -s * v / zk)  # ring pitch curve, ring frame
    p = ring(u)
    n = _outward(_fd(ring, u), p)
    big_n = p + r * n  # contact point N on the ring, ring frame
    ring_deg = np.degrees(np.arccos(np.abs(big_n[..., 0] * n[..., 1] - big_n[..., 1] * n[..., 0]) / np.linalg.norm(big_n, axis=-1)))
    wg = lambda v: _rot(_pin(design, v), -v / zh)  # WG pitch curve, WG frame
    q = wg(u)
    n_h = _rot(_outward(_fd(wg, u), q), u / zh)  # back to the fixed frame
    rod = _pin(design, u) - np.array([design.distribution_radius, 0.0])
    v = np.stack([-rod[..., 1], rod[..., 0]], -1) / np.linalg.norm(rod, axis=-1, keepdims=True)
    wg_deg = np.degrees(np.arccos(np.clip(np.abs(np.sum(n_h * v, -1)), 0, 1)))
    return ring_deg, wg_deg


@pytest.mark.parametrize("swing, ring_status", [(0.18, "pass"), (0.05, "warn"), (0.03, "fail")])
def test_pressure_angles_match_finite_differences(swing, ring_status):
    design = Design(swing_coefficient=swing)
    phi = _angles(design)
    u = _phases(design, phi)
    ring_deg, wg_deg = fd_pressure_angles(design, u)
    lift = (u > 1e-9) & (u < np.pi - 1e-9)
    worst_ring = np.where(lift, ring_deg, np.inf).min(axis=1).max()
    worst_wg = np.where(lift, wg_deg, np.inf).min(axis=1).max()
    checks = by_name(design_checks(design))
    ring, wg = checks["ring-stage pressure angle (forward)"], checks["WG-stage pressure angle (forward)"]
    # The worst case sits where two teeth's curves cross, between grid points: this grid's step is
    # 0.0018 deg of WG angle and the curves change by at most about 2 deg per deg of WG angle there, so the
    # grid maximum lies within 4e-3 deg below the true one (the check refines it; finite differences add round-off ~eps/h = 1e-10 rad, below 1e-6 deg).
    assert worst_ring - 1e-6 <= ring.value <= worst_ring + 4e-3
    assert worst_wg - 1e-6 <= wg.value <= worst_wg + 4e-3
    assert ring.status == ring_status
    assert (worst_ring > NEAR_LOCKING_DEG) == (ring_status != "pass")
    assert (worst_ring >= SELF_LOCKING_DEG) == (ring_status == "fail")


def test_self_locking_limit_is_where_friction_equals_the_useful_force():
    # mu tan(alpha) = 1 at the lock, 0.5 at the warning (module docstring), mu = 0.1
    assert 0.1 * math.tan(math.radians(SELF_LOCKING_DEG)) == pytest.approx(1.0)
    assert 0.1 * math.tan(math.radians(NEAR_LOCKING_DEG)) == pytest.approx(0.5)


def _fd_min_radius_offset_side(design, member):
    """Smallest radius of curvature where the pitch curve bends toward the offset side, from finite
    differences of the curve in its body frame (three derivatives by central differences)."""
    rate = 1.0 / design.waves if member == "wg" else design.direction / design.ring_teeth
    curve = lambda v: _rot(_pin(design, v), -rate * v)
    u = np.linspace(0, 2 * np.pi, 20001)
    h = 1e-4
    d1 = (curve(u + h) - curve(u - h)) / (2 * h)
    d2 = (curve(u + h) - 2 * curve(u) + curve(u - h)) / h**2
    n = _outward(d1, curve(u))
    kappa = np.sum(d2 * n, -1) / np.sum(d1 * d1, -1)  # > 0: bends away from the axis
    kappa = kappa if member == "ring" else -kappa  # the ring is offset outward, the WG inward
    return 1.0 / kappa.max() if kappa.max() > 0 else math.inf


@pytest.mark.parametrize("swing, status", [(0.18, "pass"), (0.25, "fail")])
def test_undercut_margin_matches_finite_differences(swing, status):
    design = Design(swing_coefficient=swing)
    checks = by_name(design_checks(design))
    for member, label in (("ring", "ring"), ("wg", "wave generator")):
        c = checks[f"undercut margin ({label})"]
        # 1e-3 mm: the h^2 error of the second difference and the 2e4-point grid near the sharpest point
        assert c.value == pytest.approx(_fd_min_radius_offset_side(design, member) - design.roller_radius, abs=1e-3)
    assert checks["undercut margin (ring)"].status == status
    assert checks["undercut margin (wave generator)"].status == "pass"


def test_check_rejects_an_unknown_status():
    with pytest.raises(ValueError, match="status='ok'"):
        Check("x", "ok", 1.0, "", "", "")


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_design_json_lists_the_checks(capsys):
    code, out, err = _run(capsys, "design", "--json")
    assert code == 0 and err == ""
    checks = json.loads(out)["checks"]
    assert {"name", "status", "value", "limit", "message"} <= set(checks[0])
    assert {c["status"] for c in checks} == {"pass"}
    code, out, _ = _run(capsys, "design")
    assert "contact coverage (forward torque)" in out and "PASS" in out


def test_cli_strict_exits_2_on_a_failed_check(tmp_path, capsys):
    cfg = tmp_path / "one_tooth.toml"
    cfg.write_text("[design]\nring_teeth = 3\nwaves = 2\n")
    code, out, err = _run(capsys, "design", str(cfg), "--json")
    assert code == 0
    statuses = {c["name"]: c["status"] for c in json.loads(out)["checks"]}
    assert statuses["contact coverage (forward torque)"] == "fail"
    code, out, err = _run(capsys, "design", str(cfg), "--strict")
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "contact coverage (forward torque)" in err and "--strict" in err
    code, _, _ = _run(capsys, "design", "--strict")
    assert code == 0


def test_to_dict_is_json_ready_for_a_single_tooth():
    """A single movable tooth has no neighbour (clearance inf) and no carrying tooth somewhere: JSON gets null."""
    d = [c.to_dict() for c in design_checks(Design(ring_teeth=3))]
    by = {c["name"]: c for c in json.loads(json.dumps(d, allow_nan=False))}  # dumps raises on inf / nan
    assert by["clearance between neighbouring rollers"]["value"] is None
    assert by["ring-stage pressure angle (forward)"]["value"] is None
