"""The one TOML writer (swingdrive.io.toml_text): what it writes reads back as the same numbers."""

from __future__ import annotations

import numpy as np
import pytest

from swingdrive.config import loads_config
from swingdrive.config.core import tomllib
from swingdrive.exceptions import ConfigError
from swingdrive.io.toml_text import dumps_config


def test_a_written_config_reads_back_bit_for_bit():
    # floats are written with repr, which round-trips exactly: 0.07 * 3 is not 0.21 and must stay so
    tables = {"design": {"rod_length": 12 + 1e-15, "ring_teeth": np.int64(12), "swing_coefficient": np.float64(0.07 * 3)},
              "errors": {"wg_eccentricity": {"magnitude": 0.006, "phase_deg": 60.0}, "rod_length": (0.001, -0.002)},
              "tolerances": {}}
    text = dumps_config(tables, "a header\nof two lines")
    assert text.startswith("# a header\n# of two lines\n\n") and "[tolerances]" not in text  # empty tables left out
    back = tomllib.loads(text)
    assert back["design"]["rod_length"] == 12 + 1e-15 and back["design"]["swing_coefficient"] == 0.07 * 3 != 0.21
    assert back["errors"] == {"wg_eccentricity": {"magnitude": 0.006, "phase_deg": 60.0}, "rod_length": [0.001, -0.002]}
    cfg = loads_config(text.replace("rod_length = [0.001, -0.002]\n", ""))  # a valid config for the library
    assert cfg.design.ring_teeth == 12 and cfg.design.rod_length == 12 + 1e-15


@pytest.mark.parametrize("value", [float("inf"), float("nan"), np.float64("-inf")])
def test_a_non_finite_number_is_refused_with_its_key(value):
    with pytest.raises(ConfigError, match=r"load\.torque=.*cannot be written to a config"):
        dumps_config({"load": {"torque": value}})


def test_an_object_is_refused_with_its_key():
    with pytest.raises(ConfigError, match=r"design\.x: cannot write a object to TOML"):
        dumps_config({"design": {"x": object()}})
