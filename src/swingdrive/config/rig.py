"""The ``[rig]`` table of a virtual test rig (speeds, encoders, noise) into a :class:`~swingdrive.rig.synth.VirtualRig`.

Units are in the key names (``_rpm``, ``_s``, ``_hz``, ``_arcsec``, ``_deg``, ``_Nm``); encoder
lines and counts are integers. What each means is in :mod:`swingdrive.rig.synth`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

from swingdrive.exceptions import ConfigError
from swingdrive.validation import check_keys, is_integer, require_number

if TYPE_CHECKING:  # the rig package loads pyarrow: imported where it is used
    from swingdrive.rig.synth import VirtualRig

RIG_KEYS = (
    "speed_rpm", "duration_s", "sample_rate_hz", "ripple_fraction", "ripple_hz",
    "input_accuracy_arcsec", "output_accuracy_arcsec", "input_noise_arcsec", "output_noise_arcsec",
    "input_lines", "output_lines", "counts_per_line", "angles", "counter_bits", "torque_Nm",
    "input_start_deg", "input_zero_deg", "output_zero_deg", "seed",
)


def rig_from_options(table: dict | None, options: dict | None = None) -> VirtualRig:
    """A :class:`VirtualRig` from a ``[rig]`` table, overridden by options that are not None.

    Parameters
    ----------
    table : dict
        The config's ``[rig]`` table (keys :data:`RIG_KEYS`; unknown keys are errors).
    options : dict
        E.g. ``vars(args)`` of the CLI; only the keys of :data:`RIG_KEYS` are used.
    """
    from swingdrive.rig.synth import VirtualRig  # here, not at the top: the rig package loads pyarrow (~40 MiB)

    table = dict(table or {})
    check_keys(table, RIG_KEYS, "[rig]")
    values = {}
    for key, value in table.items():
        if key == "angles":
            values[key] = value
        elif key in ("input_lines", "output_lines", "counts_per_line", "counter_bits", "seed"):
            if not is_integer(value):
                raise ConfigError(f"[rig].{key}={value!r}: must be an integer")
            values[key] = value
        else:
            values[key] = require_number(value, f"[rig].{key}")
    for key, value in (options or {}).items():
        if key in RIG_KEYS and value is not None:
            values[key] = value
    base = VirtualRig()
    enc_in, enc_out = base.input_encoder, base.output_encoder
    cpl = values.pop("counts_per_line", None)
    for side in ("input", "output"):
        enc = enc_in if side == "input" else enc_out
        kw = {}
        if f"{side}_lines" in values:
            kw["lines"] = values.pop(f"{side}_lines")
        if cpl is not None:
            kw["counts_per_line"] = cpl
        if f"{side}_accuracy_arcsec" in values:
            kw["accuracy_arcsec"] = values.pop(f"{side}_accuracy_arcsec")
        if f"{side}_noise_arcsec" in values:
            kw["noise_arcsec"] = values.pop(f"{side}_noise_arcsec")
        enc = replace(enc, **kw) if kw else enc
        if side == "input":
            enc_in = enc
        else:
            enc_out = enc
    return replace(base, input_encoder=enc_in, output_encoder=enc_out, **values)

