"""Property tests of the TE models over many valid designs (hypothesis)."""

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from strategies import design_kwargs

from swingdrive import Design, DesignError
from swingdrive.geometry import profile_checks
from swingdrive.te import ErrorSet, transmission_error
from swingdrive.te.api import per_tooth_te
from swingdrive.te.errors import parameter_count


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(design_kwargs(), st.integers(0, 2**32 - 1))
def test_exact_and_linear_agree_for_small_errors_on_any_valid_design(kwargs, seed):
    try:
        d = Design(**kwargs)
    except DesignError:
        assume(False)
    assume(not profile_checks(d).undercut)  # an undercut profile has no single contact to solve for
    phi = np.linspace(0.0, 2.0 * np.pi, 97)
    teeth = np.arange(d.movable_teeth)
    zero = per_tooth_te(d, ErrorSet.zero(d), phi, teeth, "exact")
    assert np.abs(zero[0]).max() < 1e-11  # nominal geometry: round-off only
    rng = np.random.default_rng(seed)
    # errors of 1e-4 of the pin's stroke (~ l 2A): the expansion parameter of the first-order model is
    # the error over the stroke, so this keeps every design equally deep in the first-order regime
    stroke = 2.0 * d.rod_length * d.swing_coefficient
    e = ErrorSet.from_vector(d, rng.normal(0.0, 1e-4 * stroke, size=parameter_count(d)))
    diffs = []
    for k in (1.0, 0.1):
        ek = e.scaled(k)
        ex, vx, _ = per_tooth_te(d, ek, phi, teeth, "exact")
        li, vl, _ = per_tooth_te(d, ek, phi, teeth, "linear")
        # a masked tooth-point is filled with 0 by contract, so finiteness means something only where valid
        assert np.all(np.isfinite(ex[vx])) and np.all(np.isfinite(li[vl]))
        assert np.all(ex[~vx] == 0.0) and np.all(li[~vl] == 0.0)
        assert vl.mean() > 0.5  # most tooth-points are compared (outside the dwell masks)
        assert vx.sum() >= 0.95 * vl.sum()  # Newton converges wherever the first-order model is valid
        both = vx & vl
        diffs.append(np.abs(ex - li)[both].max())
    # ten times smaller errors, a hundred times smaller difference: slope 2 (1.7..2.3 allows the
    # third-order term), checked where the difference is above the solver's round-off floor
    if diffs[1] > 1e-12:
        assert 10**-2.3 <= diffs[1] / diffs[0] <= 10**-1.7
    for combine in ("rigid", "loaded"):
        res = transmission_error(d, e, phi, model="exact", combine=combine)
        assert res.valid.any()  # some angle has a driving tooth: the check below is not empty
        assert np.all(np.isfinite(res.te[res.valid])) and np.all(res.te[~res.valid] == 0.0)
