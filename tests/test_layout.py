"""The one parameter layout (swingdrive.te.layout): names, groups, slices and the packing of every error type.

What must hold: the names, groups and count of :class:`ParameterLayout` agree with what
``ErrorSet.to_vector``/``from_vector`` do, for several designs and WG harmonic orders; every entry of the
registry reaches the parameter groups, both config parsers and the identification; and each block's
influence column is the derivative of the TE with respect to that parameter and of no other error
(checked against the exact contact solver by finite differences, an independent computation).
"""

import dataclasses
import math

import numpy as np
import pyarrow as pa
import pytest

from swingdrive.analysis.tolerance import default_tolerance_spec
from swingdrive.config import default_tolerance_table, errors_from_table, tolerances_from_table
from swingdrive.config.errors import errors_to_table
from swingdrive.design import PAPER_DESIGN, Design
from swingdrive.exceptions import ConfigError
from swingdrive.rig.analysis import analyze_arrays
from swingdrive.rig.identify import identify_errors
from swingdrive.rig.synth import EncoderModel, VirtualRig
from swingdrive.rig.virtual import simulate_config
from swingdrive.te import ERROR_GROUPS, ErrorSet, influence_matrix, parameter_groups, parameter_names, transmission_error
from swingdrive.te.errors import parameter_count
from swingdrive.te.first_order import Coefficients
from swingdrive.te.layout import BLOCKS, ERROR_FIELDS, ERROR_KEYS, ERROR_TYPES, ParameterLayout, layout_of

DESIGNS = [
    PAPER_DESIGN,  # Zk = 12, Zh = 2, Zb = 10
    Design(ring_teeth=8, waves=2, ring_rotation="opposite", distribution_radius=48.0, rod_length=12.0),  # Zb = 10
    Design(ring_teeth=15, waves=3),  # Zb = 12
]
ORDERS = [(), (2,), (5, 1, 3)]


def test_names_of_a_small_design_are_the_public_convention():
    """The names are public (Influence.names, the identification's JSON): pinned here for Zb = 4, Zk = 6."""
    d = Design(ring_teeth=6, waves=2)
    assert parameter_names(d, (2,)) == [
        "wg_ecc_x", "wg_ecc_y", "wg_profile_const", "wg_profile_cos[2]", "wg_profile_sin[2]",
        "rod_ecc_x[0]", "rod_ecc_x[1]", "rod_ecc_x[2]", "rod_ecc_x[3]",
        "rod_ecc_y[0]", "rod_ecc_y[1]", "rod_ecc_y[2]", "rod_ecc_y[3]",
        "rod_length[0]", "rod_length[1]", "rod_length[2]", "rod_length[3]",
        "ring_ecc_x", "ring_ecc_y", "ring_form",
        *[f"ring_radial[{k}]" for k in range(6)], *[f"ring_pitch[{k}]" for k in range(6)],
    ]
    assert parameter_count(d, (2,)) == 6 + 2 + 3 * 4 + 2 * 6  # the closed form of the old hand count


@pytest.mark.parametrize("design", DESIGNS, ids=["paper", "opposite", "Zh3"])
@pytest.mark.parametrize("orders", ORDERS, ids=["no-harmonics", "order2", "orders513"])
def test_names_groups_count_agree_with_the_vector_round_trip(design, orders):
    lay = layout_of(design, orders)
    names, groups = parameter_names(design, orders), parameter_groups(design, orders)
    assert len(names) == len(groups) == len(lay.units) == lay.count == parameter_count(design, orders)
    assert len(set(names)) == len(names)
    assert set(lay.units) == {"mm"}
    rng = np.random.default_rng(3)
    vec = rng.normal(0.0, 1e-3, lay.count)
    e = ErrorSet.from_vector(design, vec, orders)
    # the harmonics go through amplitude and phase (hypot, atan2) and back: round-off of a few ulp of 1e-3 mm
    np.testing.assert_allclose(e.to_vector(orders), vec, rtol=0, atol=1e-17)
    # the group of every name is the group whose ErrorSet fields the parameter fills, and no other
    for g in ERROR_KEYS:
        cols = lay.group_columns(g)
        assert sorted(cols.tolist()) == [k for k, gk in enumerate(groups) if gk == g]
        part = e.only(g).to_vector(orders)
        np.testing.assert_allclose(part[cols], vec[cols], rtol=0, atol=1e-17)
        assert not np.any(np.delete(part, cols))
    # each block's slice is contiguous, its columns lie inside it, and its names carry its base name
    for b in BLOCKS:
        sl, cols = lay.slice(b.name), lay.columns(b.name)
        assert sorted(cols.ravel().tolist()) == list(range(sl.start, sl.stop))
        assert all(names[c].startswith(b.name) for c in cols.ravel())


@pytest.mark.parametrize("design", DESIGNS[:2], ids=["paper", "opposite"])
def test_a_unit_parameter_is_that_error_alone(design):
    """from_vector of a unit vector sets exactly the named item of the named field (an independent reading of
    the names: base name = field, [j] = rod, [k] = space, _x/_y = component, cos/sin[n] = harmonic n)."""
    orders = (2, 4)
    names = parameter_names(design, orders)
    for c, name in enumerate(names):
        vec = np.zeros(len(names))
        vec[c] = 1.0
        e = ErrorSet.from_vector(design, vec, orders)
        assert e.is_zero is False
        base, _, idx = name.partition("[")
        idx = int(idx[:-1]) if idx else None
        if base.startswith("wg_profile"):
            wp = e.wg_profile
            if base == "wg_profile_const":
                assert wp.constant == 1.0 and all(a == 0 for _, a, _ in wp.harmonics)
            else:
                amp = {o: (a, p) for o, a, p in wp.harmonics}
                assert amp[idx] == pytest.approx((1.0, 0.0 if base.endswith("cos") else math.pi / 2))
                assert all(a == 0 for o, (a, _) in amp.items() if o != idx) and wp.constant == 0
            continue
        comp = {"x": 0, "y": 1}.get(base[-1]) if base[-2] == "_" else None
        field = base[:-2] if comp is not None else base
        value = np.asarray(getattr(e, field), float)
        expected = np.zeros(value.shape)
        expected[tuple(i for i in (idx, comp) if i is not None)] = 1.0
        assert np.array_equal(value, expected), name


def test_the_registry_covers_the_error_set_and_the_coefficients():
    """Adding an error type is a registry entry plus its field and its coefficient: all three must agree."""
    assert tuple(f.name for f in dataclasses.fields(ErrorSet)) == ERROR_FIELDS
    coeff_fields = {f.name for f in dataclasses.fields(Coefficients)}
    assert set(ERROR_FIELDS) <= coeff_fields
    assert set(ERROR_GROUPS) == set(ERROR_KEYS) == {t.key for t in ERROR_TYPES}
    assert {f for fs in ERROR_GROUPS.values() for f in fs} == set(ERROR_FIELDS)


def test_bad_harmonic_orders_are_named():
    with pytest.raises(ConfigError, match="wg_orders: harmonic order 2 given twice"):
        ParameterLayout(PAPER_DESIGN, (2, 2))
    with pytest.raises(ConfigError, match="wg_orders: harmonic order 0 must be a positive integer"):
        parameter_names(PAPER_DESIGN, (0,))
    with pytest.raises(ConfigError, match=r"parameter vector has shape \(3,\), expected \(60,\)"):
        ErrorSet.from_vector(PAPER_DESIGN, np.zeros(3))


@pytest.mark.parametrize("key", ERROR_KEYS)
def test_every_error_type_reaches_both_parsers(key):
    d = PAPER_DESIGN
    lay = layout_of(d)
    # [tolerances]: the entry of one type alone gives items of that group only, on its (shorthand) columns
    spec = tolerances_from_table({key: default_tolerance_table()[key]}, d)
    assert spec.groups == (key,)
    et = next(t for t in ERROR_TYPES if t.key == key)
    shorthand_cols = sorted(c for b in et.blocks if b.shorthand for c in lay.columns(b.name).ravel().tolist())
    assert sorted(c for it in spec.items for c in it.columns.ravel().tolist()) == shorthand_cols
    # the empty table (the paper's condition) is the default spec, item for item
    default = default_tolerance_spec(d)
    parsed = tolerances_from_table(default_tolerance_table(), d)
    assert [(i.group, i.name, i.law, i.polar, i.columns.tolist()) for i in default.items] == \
        [(i.group, i.name, i.law, i.polar, i.columns.tolist()) for i in parsed.items]
    # [errors]: the entry of one type, written from an error set, reads back as that type alone
    rng = np.random.default_rng(5)
    e = ErrorSet.from_vector(d, rng.normal(0.0, 1e-3, lay.count)).only(key)
    back = errors_from_table({key: errors_to_table(e)[key]}, d)
    np.testing.assert_allclose(back.to_vector(), e.to_vector(), rtol=0, atol=1e-15)  # via magnitude/phase in deg


@pytest.fixture(scope="module")
def zero_error_recording():
    """A short virtual rig run of the error-free paper drive (linear model, single tooth: fast)."""
    ideal = EncoderModel(accuracy_arcsec=0.0, noise_arcsec=0.1)
    rig = VirtualRig(duration_s=0.5, seed=3, input_encoder=ideal, output_encoder=ideal)
    table = pa.concat_tables(list(simulate_config(PAPER_DESIGN, ErrorSet.zero(PAPER_DESIGN), rig, model="linear",
                                                  combine="rigid")))
    a = {n: table.column(n).to_numpy() for n in table.column_names}
    return analyze_arrays(a["time_s"], a["input_deg"], a["output_deg"], PAPER_DESIGN)


@pytest.mark.parametrize("key", ERROR_KEYS)
def test_every_error_type_is_a_group_of_the_identification(zero_error_recording, key):
    ident = identify_errors(zero_error_recording, PAPER_DESIGN, groups=[key], combine="single")
    assert set(ident.groups) <= {key, "offset"} and key in ident.groups
    lay = layout_of(PAPER_DESIGN)
    assert ident.base_names == [lay.names[c] for c in lay.group_columns(key)] + ["te_offset"]


STEP_DEG = 3.0  # WG step: 720 points over the paper drive's ring revolution (i = 6), every space touched


@pytest.mark.parametrize("block", [b.name for b in BLOCKS])
def test_each_influence_column_is_the_exact_derivative_of_that_error_alone(block):
    """Finite differences of the exact TE against the linear influence column of one parameter of each block.

    The exact model solves the perturbed contact geometry (te/exact.py), independent of the coefficients and of
    the layout. The linear model is its first-order expansion (MODEL.md sect. 6), so the central difference
    (TE(+h) - TE(-h)) / 2h equals the column up to O(h^2) and the solver's round-off / h. Measured at
    h = 1e-4 mm: at most 6e-7 of the column's peak (falling as h^2: 6e-5 at 1e-3 mm), the round-off ~1e-9.
    1e-5 of the peak leaves a margin of 16 over that and is far below any wrong column (another rod, space,
    component or order gives an O(1) difference; a wrong sign 200 %). The other parameters of the same block
    (other rods or spaces, the other component) are checked to have columns of their own.
    """
    d, orders, tooth = PAPER_DESIGN, (2,), 1
    lay = layout_of(d, orders)
    b = next(x for x in BLOCKS if x.name == block)
    cols = lay.columns(block)
    item = {"one": 0, "rods": tooth, "spaces": 1, "wg_orders": 0}[b.size]  # the rod of the followed tooth
    col = int(cols[item, 1] if b.vector else cols[item])  # the second component where there are two
    inf = influence_matrix(d, model="linear", combine="single", tooth=tooth, wg_orders=orders, step_deg=STEP_DEG)
    column = inf.coeffs[:, col]
    assert np.abs(column[inf.valid]).max() > 0  # this parameter acts on this tooth
    h = 1e-4  # mm
    te = {}
    for sign in (1, -1):
        vec = np.zeros(lay.count)
        vec[col] = sign * h
        res = transmission_error(d, ErrorSet.from_vector(d, vec, orders), inf.wg_angle, model="exact",
                                 combine="single", tooth=tooth)
        te[sign] = res
    ok = inf.valid & te[1].valid & te[-1].valid
    assert ok.sum() > 0.5 * ok.size
    fd = (te[1].te - te[-1].te) / (2 * h)
    peak = np.abs(column[ok]).max()
    assert np.abs(fd[ok] - column[ok]).max() <= 1e-5 * peak
    # another item of the block (another rod, another space) or the other component has its own column
    others = [c for c in np.ravel(cols).tolist() if c != col]
    if b.size == "rods":  # the followed tooth sees its own rod only
        assert not np.any(inf.coeffs[:, [c for c in others if c not in np.ravel(cols[item]).tolist()]])
    for c in others:
        assert not np.allclose(inf.coeffs[:, c], column)


def test_every_error_type_has_its_labels():
    """The study's figure labels and the report's plain names cover every registry entry (a new type without
    them would fail in a plot or a report, not here)."""
    from swingdrive.report.names import GROUP_NAMES
    from swingdrive.te.study import GROUP_LABELS

    assert list(GROUP_LABELS)[:-1] == list(ERROR_GROUPS) and list(GROUP_LABELS)[-1] == "combined"
    assert {t.key: GROUP_NAMES[t.key] for t in ERROR_TYPES} == {t.key: t.name for t in ERROR_TYPES}
