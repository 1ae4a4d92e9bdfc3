"""What a designer asks for: the requirement file that the design search works from.

A requirement (TOML) states the duty and the limits, not the dimensions:

``[requirement]``
    ``ratio`` (exact ``Zk / Zh``) or ``tooth_pairs`` (acceptable ``[ring_teeth, waves]`` pairs),
    ``ring_rotation``, ``rated_torque`` [N·m], ``max_outer_diameter`` [mm], ``max_face_width`` [mm],
    ``allowable_pressure`` [MPa], ``min_transmission_angle`` [deg], ``min_undercut_margin`` [mm],
    ``ring_wall`` [mm] (the ring's wall outside its tooth spaces, used for the outer diameter),
    optional budgets ``te_budget_arcsec`` and ``lost_motion_budget_arcmin`` met at ``yield`` of the
    drives built to ``[tolerances]``, and the Monte Carlo settings ``te_samples``,
    ``lost_motion_samples`` and ``seed`` that make those objectives deterministic.
``[bounds]``
    ``[lo, hi]`` for each design variable (``ring_teeth``, ``waves``, ``distribution_radius``,
    ``rod_length``, ``base_radius``, ``roller_radius`` [mm], ``swing_coefficient`` [rad],
    ``face_width`` [mm]) and the list of allowed ``motion_law`` values. ``lo == hi`` fixes a variable.
``[reference]``
    Optional: the design to start from (``Design`` keys plus ``face_width``); default the paper's
    drive (Wei 2020, sect. 5) with a 10 mm face width. It is placed in the initial population.
``[tolerances]``
    Optional, as in a design config (:func:`swingdrive.config.tolerances_from_table`);
    absent = the paper's study condition, 0.006 mm on each error.
``[load]``
    Optional material and contact-law keys passed to the loaded-drive model (``face_width``,
    ``rated_torque`` and ``allowable_pressure`` come from the variables and the requirement).

Every default is chosen so that the paper's drive is a feasible point of the default requirement
(the paper's requirement): ratio 6, the paper's rig load of 20 N·m as rated torque (Wei 2020,
sect. 6), and limits that the paper's drive meets with room (its outer diameter 128.5 mm against
140 mm, its transmission angle 21.9 deg against 20 deg, its undercut margin 1.98 mm against 0.5 mm).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover
    pass

from swingdrive.config.core import read_toml_file
from swingdrive.design import RING_ROTATIONS, Design
from swingdrive.exceptions import ConfigError, DesignError
from swingdrive.motion import MOTION_LAWS
from swingdrive.validation import check_keys, is_integer, require_integer, require_number

SECTIONS = ("requirement", "bounds", "reference", "tolerances", "load")
REAL_VARIABLES = ("distribution_radius", "rod_length", "base_radius", "roller_radius", "swing_coefficient", "face_width")
VARIABLE_UNITS = {"distribution_radius": "mm", "rod_length": "mm", "base_radius": "mm", "roller_radius": "mm",
                  "swing_coefficient": "rad", "face_width": "mm", "ring_teeth": "-", "waves": "-"}
PAPER_FACE_WIDTH_MM = 10.0  # the paper gives no face width; 10 mm is the loaded-drive model's default

DEFAULTS = {
    "ratio": 6.0,  # Wei 2020, sect. 5: i = 6 (Zk = 12, Zh = 2)
    "ring_rotation": "same",
    "rated_torque": 20.0,  # [N·m] the paper's rig load (Wei 2020, sect. 6)
    "max_outer_diameter": 140.0,  # [mm] the paper's drive: 128.5 mm with the default ring wall
    "max_face_width": 20.0,  # [mm]
    "allowable_pressure": 1500.0,  # [MPa] the loaded-drive model's default (swingdrive.load.ALLOWABLE_PRESSURE_MPA:
    # ISO 6336-5 contact-stress limit of case-hardened steel, quality MQ)
    "min_transmission_angle": 20.0,  # [deg] the paper's drive: 21.9 deg (rules.min_transmission_angle)
    "min_undercut_margin": 0.5,  # [mm] the paper's drive: 1.98 mm (ring)
    "ring_wall": 8.0,  # [mm] ring wall outside the deepest tooth space (the paper states none; 8 mm
    # = 1.33 roller radii of the paper's drive)
    "te_budget_arcsec": None,
    "lost_motion_budget_arcmin": None,
    "yield": 0.99,  # the budgets hold for 99 % of built drives; also the percentile of te_p99/lost_motion_p99
    "te_samples": 2000,  # assemblies per TE Monte Carlo: the p99 of the paper drive's TE is then within
    # about +-3 % (95 % bootstrap interval); a fixed seed makes it a deterministic function of the design
    "lost_motion_samples": 64,  # assemblies per lost-motion evaluation (one stacked loaded-drive solve, ~45 ms
    # on the paper drive). Measured on the paper drive over 20 seeds: p99 of 64 = 1.78 +- 0.37 arcmin (std)
    # against 1.99 arcmin from 4096 assemblies; 128 gives 1.84 +- 0.21 at ~70 ms (docs/design.md)
    "seed": 1,
}
REQUIREMENT_KEYS = tuple(DEFAULTS) + ("tooth_pairs",)

DEFAULT_BOUNDS = {
    "ring_teeth": (6, 48),
    "waves": (1, 4),
    "distribution_radius": (30.0, 70.0),
    "rod_length": (6.0, 20.0),
    "base_radius": (20.0, 60.0),
    "roller_radius": (3.0, 10.0),
    "swing_coefficient": (0.05, 0.40),
    "face_width": (5.0, 20.0),
    "motion_law": tuple(MOTION_LAWS),
}


@dataclass(frozen=True)
class Requirement:
    """A validated requirement (see the module docstring for every key and its unit)."""

    tooth_pairs: tuple  # ((ring_teeth, waves), ...) allowed, in increasing ring_teeth
    ring_rotation: str
    rated_torque: float
    max_outer_diameter: float
    max_face_width: float
    allowable_pressure: float
    min_transmission_angle: float
    min_undercut_margin: float
    ring_wall: float
    te_budget_arcsec: float | None
    lost_motion_budget_arcmin: float | None
    yield_: float
    te_samples: int
    lost_motion_samples: int
    seed: int
    bounds: dict  # real variable -> (lo, hi)
    motion_laws: tuple
    reference: dict  # Design keys + face_width
    tolerances: dict = field(default_factory=dict)
    load: dict = field(default_factory=dict)
    ratio: float | None = None
    path: Path | None = None

    def to_dict(self) -> dict:
        """Plain values, the unit in each key's name ([N·m], [mm], [MPa], [deg], [arcsec], [arcmin])."""
        return {
            "ratio": self.ratio, "tooth_pairs": [list(p) for p in self.tooth_pairs], "ring_rotation": self.ring_rotation,
            "rated_torque_Nm": self.rated_torque, "max_outer_diameter_mm": self.max_outer_diameter,
            "max_face_width_mm": self.max_face_width, "allowable_pressure_MPa": self.allowable_pressure,
            "min_transmission_angle_deg": self.min_transmission_angle, "min_undercut_margin_mm": self.min_undercut_margin,
            "ring_wall_mm": self.ring_wall, "te_budget_arcsec": self.te_budget_arcsec,
            "lost_motion_budget_arcmin": self.lost_motion_budget_arcmin, "yield": self.yield_,
            "te_samples": self.te_samples, "lost_motion_samples": self.lost_motion_samples, "seed": self.seed,
            "bounds": {k: list(v) for k, v in self.bounds.items()}, "motion_laws": list(self.motion_laws),
            "reference": dict(self.reference),
        }


def _pair_list(value, where):
    if not isinstance(value, list) or not value:
        raise ConfigError(f"{where}={value!r}: must be a non-empty list of [ring_teeth, waves] pairs")
    pairs = []
    for k, p in enumerate(value):
        ok = isinstance(p, list) and len(p) == 2 and all(is_integer(v) for v in p)
        if not ok or p[1] < 1 or p[0] <= p[1]:
            raise ConfigError(f"{where}[{k}]={p!r}: must be [ring_teeth, waves], integers with ring_teeth > waves >= 1")
        pairs.append((int(p[0]), int(p[1])))
    return tuple(sorted(set(pairs)))


def _bound(value, name, where):
    integer = name in ("ring_teeth", "waves")
    if not isinstance(value, list) or len(value) != 2:
        raise ConfigError(f"{where}={value!r}: must be [lo, hi] [{VARIABLE_UNITS[name]}]")
    lo, hi = (require_number(v, where, unit=VARIABLE_UNITS[name]) for v in value)
    if integer and not (float(lo).is_integer() and float(hi).is_integer()):
        raise ConfigError(f"{where}={value!r}: tooth counts must be integers")
    if lo > hi:
        raise ConfigError(f"{where}={value!r}: lo must not exceed hi")
    if not integer and lo <= 0:
        raise ConfigError(f"{where}={value!r}: lo must be positive [{VARIABLE_UNITS[name]}]")
    return (int(lo), int(hi)) if integer else (lo, hi)


def requirement_from_dict(data: dict, path: Path | None = None) -> Requirement:
    """Validate the tables of a requirement file; errors name the key, the value and the rule."""
    where0 = f"requirement {path}" if path else "requirement"
    check_keys(data, SECTIONS, where0)
    for name in SECTIONS:
        if name in data and not isinstance(data[name], dict):
            raise ConfigError(f"[{name}] must be a table, got {type(data[name]).__name__}")
    req = dict(data.get("requirement", {}))
    check_keys(req, REQUIREMENT_KEYS, "[requirement]")
    vals = dict(DEFAULTS)
    positive = ("rated_torque", "max_outer_diameter", "max_face_width", "allowable_pressure", "te_budget_arcsec",
                "lost_motion_budget_arcmin")
    units = {"rated_torque": "N·m", "max_outer_diameter": "mm", "max_face_width": "mm", "allowable_pressure": "MPa",
             "te_budget_arcsec": "arcsec", "lost_motion_budget_arcmin": "arcmin", "min_transmission_angle": "deg",
             "min_undercut_margin": "mm", "ring_wall": "mm", "ratio": "-"}
    for key, value in req.items():
        where = f"[requirement].{key}"
        if key == "tooth_pairs":
            continue
        if key == "ring_rotation":
            if value not in RING_ROTATIONS:
                raise ConfigError(f"{where}={value!r}: choose one of {', '.join(RING_ROTATIONS)}")
            vals[key] = value
        elif key in ("te_samples", "lost_motion_samples", "seed"):
            vals[key] = require_integer(value, where, minimum=0 if key == "seed" else 1)
        elif key == "yield":
            v = require_number(value, where)
            if not 0.0 < v < 1.0:
                raise ConfigError(f"{where}={v:g}: must lie in (0, 1), e.g. 0.99 for 99 % of built drives")
            vals[key] = v
        else:
            v = require_number(value, where, unit=units.get(key, ""))
            if key in positive and v <= 0:
                raise ConfigError(f"{where}={v:g} {units[key]}: must be positive")
            if key == "ratio" and v <= 1:
                raise ConfigError(f"{where}={v:g}: must exceed 1 (a reducer, ratio = ring_teeth / waves)")
            if key == "min_transmission_angle" and not 0 <= v < 90:
                raise ConfigError(f"{where}={v:g} deg: must lie in [0, 90)")
            if key == "ring_wall" and v < 0:
                raise ConfigError(f"{where}={v:g} mm: must not be negative")
            vals[key] = v
    # bounds
    braw = dict(data.get("bounds", {}))
    check_keys(braw, tuple(DEFAULT_BOUNDS), "[bounds]")
    bounds = dict(DEFAULT_BOUNDS)
    for key, value in braw.items():
        where = f"[bounds].{key}"
        if key == "motion_law":
            if isinstance(value, str):
                value = [value]
            if not isinstance(value, list) or not value or any(v not in MOTION_LAWS for v in value):
                raise ConfigError(f"{where}={value!r}: must be a list of motion laws from {', '.join(MOTION_LAWS)}")
            bounds[key] = tuple(dict.fromkeys(value))
        else:
            bounds[key] = _bound(value, key, where)
    if bounds["face_width"][1] > vals["max_face_width"]:
        raise ConfigError(f"[bounds].face_width={list(bounds['face_width'])!r}: hi exceeds "
                          f"[requirement].max_face_width = {vals['max_face_width']:g} mm")
    # tooth pairs
    zk_lo, zk_hi = bounds["ring_teeth"]
    zh_lo, zh_hi = bounds["waves"]
    if "tooth_pairs" in req:
        if "ratio" in req:
            raise ConfigError("[requirement]: give either ratio or tooth_pairs, not both")
        pairs = _pair_list(req["tooth_pairs"], "[requirement].tooth_pairs")
        ratio = None
    else:
        ratio = vals["ratio"]
        pairs = tuple((zk, zh) for zh in range(max(zh_lo, 1), zh_hi + 1) for zk in range(max(zk_lo, zh + 1), zk_hi + 1)
                      if abs(zk / zh - ratio) <= 1e-9 * ratio)
        if not pairs:
            raise ConfigError(f"[requirement].ratio={ratio:g}: no tooth counts ring_teeth in [{zk_lo}, {zk_hi}], "
                              f"waves in [{zh_lo}, {zh_hi}] ([bounds]) give ring_teeth / waves = {ratio:g} exactly")
    pairs = tuple(sorted(pairs))
    real = {k: bounds[k] for k in REAL_VARIABLES}
    # reference design
    ref_raw = dict(data.get("reference", {}))
    check_keys(ref_raw, Design.keys() + ("face_width",), "[reference]")
    ref = Design().to_dict()
    ref["face_width"] = PAPER_FACE_WIDTH_MM
    ref["ring_rotation"] = vals["ring_rotation"]
    ref.update(ref_raw)
    try:
        Design(**{k: v for k, v in ref.items() if k != "face_width"})
    except DesignError as exc:
        raise ConfigError(f"[reference]: not a valid design ({exc})") from None
    # tolerances and load are validated where they are used, once, here
    tol = dict(data.get("tolerances", {}))
    if tol:
        from swingdrive.config import tolerances_from_table

        tolerances_from_table(tol, Design(**{k: v for k, v in ref.items() if k != "face_width"}))
    load = dict(data.get("load", {}))
    for key in ("face_width", "rated_torque", "allowable_pressure"):
        if key in load:
            raise ConfigError(f"[load].{key}: set it in [requirement] or [bounds] of a requirement file, not in [load]")
    if load:
        from swingdrive.config import load_spec_from_table

        load_spec_from_table(dict(load, face_width=ref["face_width"], rated_torque=vals["rated_torque"],
                                  allowable_pressure=vals["allowable_pressure"]))
    return Requirement(
        tooth_pairs=pairs, ring_rotation=vals["ring_rotation"], rated_torque=vals["rated_torque"],
        max_outer_diameter=vals["max_outer_diameter"], max_face_width=vals["max_face_width"],
        allowable_pressure=vals["allowable_pressure"], min_transmission_angle=vals["min_transmission_angle"],
        min_undercut_margin=vals["min_undercut_margin"], ring_wall=vals["ring_wall"],
        te_budget_arcsec=vals["te_budget_arcsec"], lost_motion_budget_arcmin=vals["lost_motion_budget_arcmin"],
        yield_=vals["yield"], te_samples=vals["te_samples"], lost_motion_samples=vals["lost_motion_samples"],
        seed=vals["seed"], bounds=real, motion_laws=tuple(bounds["motion_law"]), reference=ref, tolerances=tol,
        load=load, ratio=ratio, path=path,
    )


def requirement_of_config(tolerances: dict, load_table: dict) -> Requirement:
    """The requirement of a drive's own config (``swingdrive sweep CONFIG`` without ``--requirement``, the
    web app's sweep): its ``[tolerances]`` and its ``[load]`` table, whose rated torque [N·m] and allowable
    pressure [MPa] become the requirement's, whose face width [mm] bounds the face width (at least 20 mm),
    and whose other keys (material, torque, contact law) are the load figures."""
    table = {"requirement": {k: load_table[k] for k in ("rated_torque", "allowable_pressure") if k in load_table},
             "load": {k: v for k, v in load_table.items() if k not in ("face_width", "rated_torque", "allowable_pressure")}}
    if tolerances:
        table["tolerances"] = dict(tolerances)
    if "face_width" in load_table:
        table["requirement"]["max_face_width"] = max(float(load_table["face_width"]), 20.0)
    return requirement_from_dict(table)


def paper_requirement() -> Requirement:
    """The default requirement: every default (the paper's requirement; the paper's drive is feasible)."""
    return requirement_from_dict({})


def load_requirement(path: str | Path | None) -> Requirement:
    """Read a requirement TOML file; ``None`` is :func:`paper_requirement`."""
    if path is None:
        return paper_requirement()
    path = Path(path)
    return requirement_from_dict(read_toml_file(path, "requirement"), path)
