"""The virtual rig driven by the TE model: a config's drive and ``[errors]`` -> a recording.

:mod:`swingdrive.rig.synth` is signal-level (it takes any TE function); this module supplies the
TE of a real configuration from :func:`swingdrive.te.transmission_error` (``exact`` model and
``loaded`` teeth by default: the paper's rig runs under 20 N m, so every driving tooth stays in
contact, MODEL.md sect. 7) and reads the rig's settings from the config's ``[rig]`` table, which
takes the same names as the ``rig simulate`` options:

.. code-block:: toml

    [rig]
    speed_rpm = 1600          # r/min (Wei 2020, sect. 6)
    duration_s = 2.0
    sample_rate_hz = 20000
    input_accuracy_arcsec = 2   # Wei 2020, sect. 6
    output_accuracy_arcsec = 10
    seed = 1

The model TE is computed once over a whole period of the drive (one ring revolution for the
paper's drive, ``Zh / gcd(Zk, Zh)`` in general) at ``step_deg`` of WG angle and interpolated
linearly in between. Under load the TE jumps where a tooth takes over, so it has harmonics far
above the expected orders, and linear interpolation smooths every jump over one step (a gain of
about ``1 - (k delta)^2 / 12`` at order ``k`` for a step ``delta`` of ring angle). The default
0.1 deg of WG angle (0.017 deg of ring angle) keeps that below 0.2 % up to order 550; at 0.5 deg
the smoothing was enough to bias the identification of the weakly separable error combinations
by about 1.5 sigma in the tests.
"""

from __future__ import annotations

import math

import numpy as np

from swingdrive.exceptions import ConfigError
from swingdrive.rig.analysis import hunting_revolutions
from swingdrive.rig.synth import EncoderModel, VirtualRig, periodic_te

MODEL_STEP_DEG = 0.1  # WG step of the model curve [deg]; see the module docstring


def model_curve(design, errors, *, model: str = "exact", combine: str = "loaded", step_deg: float = MODEL_STEP_DEG):
    """The model TE over one period of the drive, invalid points filled by periodic interpolation.

    Parameters
    ----------
    design : Design
    errors : ErrorSet
    model, combine : str
        See :func:`swingdrive.te.transmission_error`.
    step_deg : float
        WG angle step [deg].

    Returns
    -------
    dict
        ``wg_angle`` [rad], ``ring_angle`` [rad], ``te`` [rad], ``period`` [rad of WG angle],
        ``invalid`` (number of filled points), ``peak_to_peak_deg``.
    """
    from swingdrive.te import transmission_error

    if not (isinstance(step_deg, (int, float)) and math.isfinite(step_deg) and 0 < step_deg <= 10):
        raise ConfigError(f"step_deg={step_deg!r}: must be a WG step in (0, 10] deg")
    revs = hunting_revolutions(design)
    period = 2.0 * math.pi * design.ratio * revs
    n = int(round(math.degrees(period) / step_deg))
    phi = np.arange(n) * (period / n)
    res = transmission_error(design, errors, phi, model=model, combine=combine)
    te = np.asarray(res.te, float)
    ok = np.asarray(res.valid, bool) & np.isfinite(te)
    if not ok.any():
        raise ConfigError(f"model={model!r}, combine={combine!r}: the model gives no valid TE point for this design")
    if not ok.all():
        te = np.interp(phi, phi[ok], te[ok], period=period)
    return {
        "wg_angle": phi,
        "ring_angle": phi / design.signed_ratio,
        "te": te,
        "period": period,
        "invalid": int(np.count_nonzero(~ok)),
        "peak_to_peak_deg": float(np.degrees(te.max() - te.min())),
    }


def model_te_function(design, errors, *, model: str = "exact", combine: str = "loaded", step_deg: float = MODEL_STEP_DEG):
    """The model TE of a config as a function for :func:`swingdrive.rig.synth.simulate`.

    Parameters
    ----------
    design : Design
    errors : ErrorSet
        The drive's errors (a config's ``[errors]`` table parsed by :func:`swingdrive.config.errors_from_table`).

    Returns
    -------
    (callable, dict)
        ``te(wg_angle [rad]) -> [rad]`` and the curve of :func:`model_curve`.
    """
    curve = model_curve(design, errors, model=model, combine=combine, step_deg=step_deg)
    return periodic_te(curve["wg_angle"], curve["te"], curve["period"]), curve


def simulate_config(design, errors, rig: VirtualRig = VirtualRig(), *, model: str = "exact", combine: str = "loaded", step_deg: float = MODEL_STEP_DEG):
    """Tables of a virtual recording of ``design`` with ``errors`` (see :func:`swingdrive.rig.synth.simulate`)."""
    from swingdrive.rig.synth import simulate

    te, _ = model_te_function(design, errors, model=model, combine=combine, step_deg=step_deg)
    return simulate(te, design.signed_ratio, rig)


__all__ = ["EncoderModel", "model_curve", "model_te_function", "simulate_config"]
