"""The loaded drive: elastic contact, load sharing, torsional stiffness, lost motion, contact stress.

MODEL.md sect. 9; derivation and datasheet definitions in ``docs/load.md``. No plotting and no CLI
here: :mod:`swingdrive.plot.load_plots` draws, :mod:`swingdrive.cli.load_cmds` prints.
"""

from swingdrive.load.datasheet import (
    Datasheet,
    TorqueAngleCurve,
    datasheet,
    datasheet_positions,
    torque_angle_curve,
    torque_capacity,
)
from swingdrive.load.solver import (
    LoadSolution,
    linear_gap,
    relative_radius,
    solve_load,
    tooth_set,
)
from swingdrive.load.spec import (
    ALLOWABLE_PRESSURE_MPA,
    CONTACT_LAWS,
    LOAD_KEYS,
    PAPER_RIG_TORQUE_NM,
    LoadSpec,
    hertz_line_contact,
    palmgren_approach,
    reduced_modulus,
)

__all__ = [
    "ALLOWABLE_PRESSURE_MPA",
    "CONTACT_LAWS",
    "LOAD_KEYS",
    "PAPER_RIG_TORQUE_NM",
    "Datasheet",
    "LoadSolution",
    "LoadSpec",
    "TorqueAngleCurve",
    "datasheet",
    "datasheet_positions",
    "hertz_line_contact",
    "linear_gap",
    "palmgren_approach",
    "reduced_modulus",
    "relative_radius",
    "solve_load",
    "tooth_set",
    "torque_angle_curve",
    "torque_capacity",
]
