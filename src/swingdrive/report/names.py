"""Plain names, symbols and units of the quantities a report shows, and one number format.

A report reads ``Pivot circle radius rc = 48.00 mm``, not ``distribution_radius 48.0``. The raw
keys and full-precision values stay in the report's appendix.
"""

from __future__ import annotations

import math

import numpy as np

from swingdrive.te.layout import ERROR_TYPE, PAPER_ORDER

SIG = 4  # significant figures of every number in the body of a report

# key -> (plain name, symbol, unit); the keys are those of swingdrive.kinematics.design_summary
DESIGN_NAMES = {
    "ring_teeth": ("Ring teeth", "Zk", ""),
    "waves": ("Wave-generator lobes", "Zh", ""),
    "movable_teeth": ("Movable teeth (swing rods)", "Zb", ""),
    "ratio": ("Reduction ratio", "i = Zk/Zh", ""),
    "ring_rotation": ("Ring turns, relative to the wave generator", "s", ""),
    "distribution_radius": ("Pivot circle radius", "rc", "mm"),
    "rod_length": ("Swing-rod length", "l", "mm"),
    "base_radius": ("Wave-generator base-circle radius", "r0", "mm"),
    "roller_radius": ("Roller radius", "r", "mm"),
    "swing_coefficient": ("Swing coefficient (semi-amplitude)", "A", "rad"),
    "motion_law": ("Motion law of the swing", "", ""),
    "beta0_deg": ("Base swing angle", "β0", "deg"),
    "beta_max_deg": ("Largest swing angle", "β0 + 2A", "deg"),
    "swing_deg": ("Full swing", "2A", "deg"),
    "pitch_radius_mm": ("Pitch radius (pin at mid-swing)", "rp", "mm"),
    "pin_radius_min_mm": ("Pin circle, smallest radius", "|OO1| min", "mm"),
    "pin_radius_max_mm": ("Pin circle, largest radius", "|OO1| max", "mm"),
    "wg_profile_radius_min_mm": ("Wave-generator profile, smallest radius", "", "mm"),
    "wg_profile_radius_max_mm": ("Wave-generator profile, largest radius", "", "mm"),
    "ring_profile_radius_min_mm": ("Ring profile, smallest radius", "", "mm"),
    "ring_profile_radius_max_mm": ("Ring profile, largest radius", "", "mm"),
    "ring_min_curvature_radius_mm": ("Ring pitch curve, smallest radius of curvature (offset side)", "ρK", "mm"),
    "wg_min_curvature_radius_mm": ("Wave-generator pitch curve, smallest radius of curvature (offset side)", "ρH", "mm"),
    "undercut_limit_swing_coefficient_rad": ("Swing coefficient at which the ring undercuts", "A max", "rad"),
    "swing_coefficient_margin_rad": ("Margin of the swing coefficient to undercut", "A max - A", "rad"),
    "wg_pressure_angle_deg": ("Wave-generator pressure angle over the lift (min - max)", "αH", "deg"),
    "ring_pressure_angle_deg": ("Ring pressure angle over the lift (min - max)", "αK", "deg"),
    "ring_max_transmission_angle_deg": ("Best ring transmission angle", "90° - αK min", "deg"),
}
# In the body of the report: the dimensions, then the derived quantities (checks carry the rest).
DIMENSION_KEYS = ("ring_teeth", "waves", "movable_teeth", "ratio", "ring_rotation", "distribution_radius", "rod_length",
                  "base_radius", "roller_radius", "swing_coefficient", "motion_law")
DERIVED_KEYS = ("beta0_deg", "beta_max_deg", "swing_deg", "pitch_radius_mm", "pin_radius_min_mm", "pin_radius_max_mm",
                "wg_profile_radius_min_mm", "wg_profile_radius_max_mm", "ring_profile_radius_min_mm",
                "ring_profile_radius_max_mm", "ring_min_curvature_radius_mm", "wg_min_curvature_radius_mm",
                "undercut_limit_swing_coefficient_rad", "swing_coefficient_margin_rad", "wg_pressure_angle_deg",
                "ring_pressure_angle_deg", "ring_max_transmission_angle_deg")

GROUP_NAMES = {  # the plain name of each error type (the registry's), in the paper's order (Wei 2020, Fig. 6)
    **{key: ERROR_TYPE[key].name for key in PAPER_ORDER},
    "combined": "All errors together",
}
MODEL_NAMES = {
    "paper": "paper (Wei 2020 eqs 25-27 as printed)",
    "linear": "linear (signed first order)",
    "exact": "exact (contact solved by Newton)",
}
COMBINE_NAMES = {"single": "one tooth followed", "rigid": "rigid ring, most advanced driving tooth", "loaded": "teeth sharing load"}


def num(value, sig: int = SIG) -> str:
    """A number with ``sig`` significant figures, plain notation from 1e-3 to 1e6, never ``nan``.

    Integers print as integers; ``None`` and NaN as "-"; infinity as "none" (no limit reached).
    """
    if value is None:
        return "-"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    v = float(value)
    if math.isnan(v):
        return "-"
    if math.isinf(v):
        return "none" if v > 0 else "-none"
    if v == 0.0:
        return "0"
    mag = math.floor(math.log10(abs(v)))
    if -3 <= mag < 6:
        decimals = max(sig - 1 - mag, 0)
        return f"{v:.{decimals}f}"
    return f"{v:.{sig - 1}e}"


def value_text(value, unit: str = "") -> str:
    """A number (or a ``[min, max]`` pair, or a word) with its unit."""
    if isinstance(value, (list, tuple)) and len(value) == 2:
        text = f"{num(value[0])} - {num(value[1])}"
    elif isinstance(value, str):
        text = value
    else:
        text = num(value)
    return f"{text} {unit}".rstrip() if unit and text not in ("-", "none") else text


def design_row(key: str, value) -> list[str]:
    """``[plain name, symbol, value with unit]`` of a design-summary quantity."""
    name, symbol, unit = DESIGN_NAMES.get(key, (key.replace("_", " "), "", ""))
    if key == "ring_rotation":
        value = "the same way" if value == "same" else "the opposite way"
    if key == "ratio":
        value = float(value)
    return [name, symbol, value_text(value, unit)]
