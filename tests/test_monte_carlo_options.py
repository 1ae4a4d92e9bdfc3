"""MonteCarloOptions: the settings of a tolerance Monte Carlo, checked once; keyword arguments are its fields."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from swingdrive.analysis.tolerance import MonteCarloOptions, monte_carlo
from swingdrive.design import Design
from swingdrive.exceptions import ConfigError

D = Design()


def test_options_and_keywords_give_the_same_run_and_keywords_replace_fields():
    opts = MonteCarloOptions(samples=300, seed=4, step_deg=6.0)
    a = monte_carlo(D, None, opts)
    b = monte_carlo(D, None, samples=300, seed=4, step_deg=6.0)
    assert np.array_equal(a.peak_to_peak, b.peak_to_peak) and a.info == b.info  # same draws, same products: bitwise
    c = monte_carlo(D, None, opts, seed=5)  # an override replaces the field, the rest is kept
    assert (c.samples, c.seed) == (300, 5) and not np.array_equal(c.peak_to_peak, a.peak_to_peak)
    assert opts.seed == 4  # the options object is not changed


@pytest.mark.parametrize(("field", "value", "message"), [
    ("samples", 0, r"samples=0: must be an integer >= 1"),
    ("samples", True, r"samples=True: must be an integer >= 1"),  # a bool is not a count
    ("seed", -1, r"seed=-1: must be an integer >= 0"),
    ("model", "exakt", r"model='exakt': choose one of"),
    ("combine", "single", r"combine='single': choose one of"),
    ("exact_check", 2.5, r"exact_check=2.5: must be an integer >= 1"),
    ("spec_rad", -1e-4, r"spec="),
    ("callback", 3, r"callback=3: must be callable as callback\(done, total\)"),
    ("store_limit", 0, r"store_limit=0: must be an integer >= 1"),
    ("scheduler", "nonsense", r"scheduler='nonsense': must be a dask.distributed address"),
])
def test_every_field_is_checked_when_the_options_are_made(field, value, message):
    with pytest.raises(ConfigError, match=message):
        MonteCarloOptions(**{field: value})
    good = MonteCarloOptions()
    with pytest.raises(ConfigError, match=message):  # a copy with a field changed is checked again
        dataclasses.replace(good, **{field: value})
    with pytest.raises(ConfigError, match=message):  # and so is the keyword of monte_carlo
        monte_carlo(D, None, **{field: value})


def test_checked_values_are_normalised_and_the_object_is_frozen():
    opts = MonteCarloOptions(samples=np.int64(500), scheduler="  local ", exact_check=0)
    assert type(opts.samples) is int and opts.samples == 500 and opts.scheduler == "local"
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.samples = 10


def test_an_unknown_keyword_or_a_wrong_options_object_is_an_error():
    with pytest.raises(TypeError, match=r"unexpected keyword argument 'sample'"):
        monte_carlo(D, None, sample=10)
    with pytest.raises(ConfigError, match=r"options=dict: give a MonteCarloOptions or None"):
        monte_carlo(D, None, {"samples": 10})
