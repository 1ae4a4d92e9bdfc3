"""Design validation: every rule a buildable drive must meet, and its error message.

Truth tests: each rule of issue 2 has a design that breaks only that rule and must raise a
DesignError naming the parameter, its value and the rule (STYLE.md). Property tests (hypothesis):
over designs drawn near the paper's proportions, construction either succeeds and every library
output is finite, or raises the documented DesignError, never anything else.
"""

import json
import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import design_kwargs

from swingdrive.config import loads_config
from swingdrive.design import PAPER_DESIGN, Design
from swingdrive.exceptions import ConfigError, DesignError
from swingdrive.geometry import actual_profile, pin_tooth0, profile_checks
from swingdrive.io.jsonable import to_jsonable
from swingdrive.kinematics import design_summary, mesh_state

# --- the paper's drive -------------------------------------------------------------------------


def test_defaults_are_the_paper_example():
    # Wei 2020 sect. 5: Zk = 12, Zh = 2, rc = 48, l = 12, r0 = 40, r = 6 mm, A = 0.18.
    d = Design()
    assert (d.ring_teeth, d.waves, d.movable_teeth) == (12, 2, 10)
    assert (d.distribution_radius, d.rod_length, d.base_radius, d.roller_radius) == (48.0, 12.0, 40.0, 6.0)
    assert d.swing_coefficient == 0.18 and d.ratio == 6.0 and d.signed_ratio == 6.0
    assert PAPER_DESIGN == d


def test_empty_design_section_is_the_paper_drive():
    assert loads_config("[design]\n").design == Design()
    assert loads_config("").design == Design()


def test_beta0_puts_the_roller_on_the_base_circle():
    # MODEL.md sect. 2: |O O1(beta0)| = r0 + r, checked on the pin position itself (not the formula).
    d = Design()
    x, _, _ = pin_tooth0(d, np.array([0.0]))
    assert np.linalg.norm(x[0]) == pytest.approx(d.base_radius + d.roller_radius, abs=1e-12)
    assert math.degrees(d.beta0) == pytest.approx(73.2501, abs=1e-4)  # regression of the law of cosines


def test_opposite_rotation_uses_zk_plus_zh_rods():
    # MODEL.md sect. 1: Zb = Zk + Zh gives the same ratio magnitude with the ring turning the other way.
    d = Design(ring_rotation="opposite")
    assert d.movable_teeth == 14 and d.ratio == 6.0 and d.signed_ratio == -6.0


def test_unknown_config_key_is_an_error():
    with pytest.raises(ConfigError, match=r"unknown key 'rod_lenght' \(did you mean 'rod_length'\?\)"):
        loads_config("[design]\nrod_lenght = 12.0\n")


def test_integral_float_tooth_count_is_accepted_as_int():
    d = Design(ring_teeth=12.0)
    assert d.ring_teeth == 12 and isinstance(d.ring_teeth, int)


# --- one test per rule ----------------------------------------------------------------------------

RULES = [
    # (overrides of the paper design, expected message pattern)
    (dict(ring_teeth=12.5), r"ring_teeth=12\.5: must be an integer tooth count"),
    (dict(waves=True), r"waves=True: must be an integer tooth count"),
    (dict(waves="2"), r"waves='2': must be an integer tooth count"),
    (dict(waves=0), r"waves=0: a wave generator needs at least 1 lobe"),
    # regression: an integral float skipped the minimum check and waves=0.0 crashed (ZeroDivisionError)
    (dict(waves=0.0), r"waves=0: a wave generator needs at least 1 lobe"),
    (dict(waves=-2.0), r"waves=-2: a wave generator needs at least 1 lobe"),
    (dict(ring_teeth=2), r"ring_teeth=2: must exceed waves=2"),
    (dict(distribution_radius=-48.0), r"distribution_radius=-48 mm: must be a positive finite number"),
    (dict(rod_length=0.0), r"rod_length=0 mm: must be a positive finite number"),
    (dict(base_radius=float("nan")), r"base_radius=nan mm: must be a positive finite number"),
    (dict(roller_radius=float("inf")), r"roller_radius=inf mm: must be a positive finite number"),
    (dict(swing_coefficient=-0.1), r"swing_coefficient=-0.1 rad: must be a positive finite number"),
    (dict(rod_length="12"), r"rod_length='12': must be a number \[mm\]"),
    (dict(motion_law="sinus"), r"motion_law='sinus': unknown, choose one of harmonic, cycloidal, quintic"),
    (dict(ring_rotation="left"), r"ring_rotation='left': choose one of same, opposite"),
    # the roller fits: r0 + r strictly inside (|rc - l|, rc + l) = (36, 60) mm
    # the message names every parameter of the rule, first the one whose paper value would satisfy it
    (dict(roller_radius=21.0), r"roller_radius=21 mm, base_radius=40 mm, distribution_radius=48 mm, rod_length=12 mm: "
                               r"the roller would not fit, r0 \+ r = 61 mm must lie in .* = \(36, 60\) mm"),
    (dict(base_radius=30.0), r"base_radius=30 mm, roller_radius=6 mm, .*: the roller would not fit, r0 \+ r = 36 mm must lie in"),
    # the swing stays below pi: beta0 + 2A < 180 deg (beta0 = 73.25 deg)
    (dict(swing_coefficient=1.0), r"swing_coefficient=1 rad: the swing must stay below pi, beta0 \+ 2A = 187\.84 deg >= 180 deg"),
]


@pytest.mark.parametrize("overrides, message", RULES, ids=[m.split(":")[0] for _, m in RULES])
def test_each_rule_has_its_message(overrides, message):
    with pytest.raises(DesignError, match=message):
        Design(**overrides)


# Geometric rules over the whole cycle; each design was found to break exactly that rule first.
CLEARANCE_RULES = [
    (
        dict(ring_teeth=24, distribution_radius=46.0, rod_length=39.0, roller_radius=14.0, swing_coefficient=0.51, base_radius=34.0),
        r"ring_teeth=24, .*roller_radius=14 mm.*: neighbouring rollers collide, their centres come within 12\.649 mm "
        r"< 2 roller_radius = 28 mm",
    ),
    (
        dict(ring_teeth=9, distribution_radius=45.0, rod_length=26.0, roller_radius=14.0, swing_coefficient=0.56, base_radius=24.0),
        r"roller_radius=14 mm, ring_teeth=9, .*: a roller hits the neighbouring swing rod, clearance -0\.95\d mm <= 0",
    ),
    (
        dict(ring_teeth=22, distribution_radius=35.0, rod_length=39.0, roller_radius=6.0, swing_coefficient=0.09, base_radius=42.0),
        r"rod_length=39 mm: neighbouring swing rods cross during the cycle",
    ),
    (
        dict(ring_teeth=9, distribution_radius=50.0, rod_length=22.0, roller_radius=4.0, swing_coefficient=0.06, base_radius=67.0),
        r"rod_length=22 mm: the swing rod cuts into the wave generator \(penetration \d+\.\d+ mm\)",
    ),
]


@pytest.mark.parametrize("overrides, message", CLEARANCE_RULES, ids=["rollers", "roller-rod", "rods-cross", "rod-wg"])
def test_clearance_rules_have_their_messages(overrides, message):
    with pytest.raises(DesignError, match=message):
        Design(**overrides)


def test_neighbouring_rollers_collide_exactly_when_centres_closer_than_2r():
    # Independent check of the roller rule on the paper drive: the smallest centre distance of
    # neighbours over a revolution, computed here from the pin positions; a roller just below half
    # of it passes, one just above fails (the 720-step check resolves the minimum to ~1e-3 mm).
    d = Design()
    phi = np.linspace(0.0, 2.0 * np.pi, 3600, endpoint=False)
    o1 = mesh_state(d, phi, [0, 1]).O1
    gap = np.linalg.norm(o1[:, 0] - o1[:, 1], axis=-1).min()
    ok = dict(roller_radius=0.5 * gap - 0.01, base_radius=46.0 - (0.5 * gap - 0.01))
    bad = dict(roller_radius=0.5 * gap + 0.01, base_radius=46.0 - (0.5 * gap + 0.01))
    Design(**ok)
    with pytest.raises(DesignError, match="neighbouring rollers collide"):
        Design(**bad)


def test_undercut_is_reported_not_raised():
    # MODEL.md sect. 3: the ring undercuts above A ~ 0.23; the design is still valid, the report flags it.
    d = Design(swing_coefficient=0.25)
    checks = profile_checks(d)
    assert checks.ring_undercut and not checks.wg_undercut and checks.undercut
    assert checks.ring_undercut_margin_mm < 0
    assert re.match(r"ring profile undercut: pitch-curve radius of curvature \d\.\d{3} mm < roller_radius 6 mm", checks.messages()[0])
    assert not profile_checks(Design()).undercut and profile_checks(Design()).messages() == []


# --- properties over many designs --------------------------------------------------------------


MESSAGE = re.compile(r"^[a-z_]+=\S+ ?(mm|rad)?(, [a-z_]+=\S+ ?(mm|rad)?)*: ")  # every DesignError names parameter=value first (all the rule involves)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(design_kwargs())
def test_valid_designs_give_finite_results_invalid_ones_the_documented_error(kwargs):
    try:
        d = Design(**kwargs)
    except DesignError as exc:
        assert MESSAGE.match(str(exc)), str(exc)
        return
    summary = design_summary(d)
    json.dumps(to_jsonable(summary), allow_nan=False)  # the CLI's JSON must be valid
    for key in ("ring_min_curvature_radius_mm", "wg_min_curvature_radius_mm", "pitch_radius_mm", "beta0_deg"):
        assert not math.isnan(summary[key])
    phi = np.linspace(0.0, 2.0 * np.pi, 50)
    state = mesh_state(d, phi)
    for name in ("O1", "M", "N", "n_H", "n_K", "OR", "O2U", "OT", "O2V", "pressure_angle_wg", "pressure_angle_ring"):
        assert np.all(np.isfinite(getattr(state, name))), name
    # i_H, i_K are NaN exactly at the dwell points and finite elsewhere
    assert np.array_equal(np.isnan(state.i_H), state.dwell)
    assert np.all(np.isfinite(actual_profile(d, np.linspace(0, 2 * np.pi, 200), "ring")))


@settings(max_examples=40, deadline=None)
@given(design_kwargs(), st.floats(0.001, 0.5), st.booleans())
def test_a_roller_outside_the_fit_interval_is_always_rejected(kwargs, excess, above):
    # Move r0 + r just outside (|rc - l|, rc + l): the fit rule must fire with its message,
    # whatever the other (possibly also bad) clearances are, because it is checked first.
    rc, l = kwargs["distribution_radius"], kwargs["rod_length"]
    rb = (rc + l) * (1 + excess) if above else abs(rc - l) * (1 - excess)
    kwargs.update(base_radius=rb - kwargs["roller_radius"])
    if kwargs["base_radius"] <= 0:
        kwargs["base_radius"] = 0.5 * rb
        kwargs["roller_radius"] = 0.5 * rb
    with pytest.raises(DesignError, match=r"the roller would not fit, r0 \+ r = .* must lie in"):
        Design(**kwargs)


@settings(max_examples=30, deadline=None)
@given(design_kwargs(), st.floats(0.0, 1.0))
def test_a_swing_reaching_pi_is_always_rejected(kwargs, extra):
    # beta0 + 2A >= pi must be rejected with the swing message (roller fit is valid by construction).
    rc, l = kwargs["distribution_radius"], kwargs["rod_length"]
    rb = kwargs["base_radius"] + kwargs["roller_radius"]
    beta0 = math.acos((rc**2 + l**2 - rb**2) / (2 * rc * l))
    kwargs["swing_coefficient"] = 0.5 * (math.pi - beta0) * (1.0 + extra) + 1e-9
    with pytest.raises(DesignError, match=r"swing_coefficient=\S+ rad: the swing must stay below pi"):
        Design(**kwargs)


@settings(max_examples=30, deadline=None)
@given(design_kwargs())
def test_clearance_check_agrees_with_an_independent_roller_gap(kwargs):
    # For every valid design no two rollers (any pair, not only neighbours) overlap, checked here at
    # a different sampling. The library samples 720 steps; between steps the gap can dip by at most
    # (|d gap/d phi| * dphi / 2) ~ 2 l Zh A * pi/720 ~ 1% of l, hence the tolerance below.
    try:
        d = Design(**kwargs)
    except DesignError:
        return
    phi = np.linspace(0.0, 2.0 * np.pi, 1001)
    o1 = mesh_state(d, phi).O1
    zb = d.movable_teeth
    for j in range(1, zb):
        gap = np.linalg.norm(o1[:, 0] - o1[:, j], axis=-1).min()
        assert gap > 2 * d.roller_radius - 0.01 * d.rod_length * d.waves * d.swing_coefficient * 2 * np.pi
