"""swingdrive: design and transmission-error analysis of swing-rod movable teeth drives.

Implements R. Wei, H. Jin, Y. Yi, "Research on the transmission error of swing-rod movable
teeth transmission system", Mechanics & Industry 21, 409 (2020), cited as "Wei 2020, eq. (N)",
following the project's model contract (docs/model.md).

The main entry points are importable from here (README, "Python")::

    import swingdrive as sd
    cfg = sd.load_config("my.toml")                      # or sd.Design(...) and sd.errors_from_table(...)
    res = sd.transmission_error(cfg.design, sd.paper_errors(cfg.design), model="exact")
    res.plot(); res.to_dict()
    mc = sd.monte_carlo(cfg.design, cfg.tolerance_spec(), samples=20_000, seed=1)

Everything but :class:`Design` and the exceptions is imported on first use, so that
``import swingdrive`` (and the CLI's start-up) stays light.
"""

import importlib

from swingdrive.design import PAPER_DESIGN, Design
from swingdrive.exceptions import ConfigError, DataError, DesignError, SwingdriveError

__version__ = "0.1.0"

_LAZY = {  # public name -> the module that defines it
    "Config": "swingdrive.config", "load_config": "swingdrive.config", "loads_config": "swingdrive.config",
    "design_summary": "swingdrive.kinematics", "mesh_state": "swingdrive.kinematics",
    "ErrorSet": "swingdrive.te.errors", "errors_from_table": "swingdrive.config",
    "paper_errors": "swingdrive.te.errors", "paper_error_table": "swingdrive.config",
    "TEResult": "swingdrive.te.api", "transmission_error": "swingdrive.te.api", "influence_matrix": "swingdrive.te.api",
    "paper_study": "swingdrive.te.study", "verify": "swingdrive.te.study",
    "ToleranceResult": "swingdrive.analysis.tolerance", "monte_carlo": "swingdrive.analysis.tolerance",
    "tolerances_from_table": "swingdrive.config", "ToleranceSpec": "swingdrive.analysis.tolerance",
    "default_tolerance_table": "swingdrive.config", "load_spec_from_table": "swingdrive.config",
    "one_at_a_time": "swingdrive.analysis.sensitivity", "sobol_indices": "swingdrive.analysis.sensitivity",
    "allocate": "swingdrive.analysis.allocation",
    "analyze_file": "swingdrive.rig.analysis", "analyze_arrays": "swingdrive.rig.analysis",
    "compare_with_model": "swingdrive.rig.compare", "identify_errors": "swingdrive.rig.identify",
    "VirtualRig": "swingdrive.rig.synth", "simulate_config": "swingdrive.rig.virtual",
    "write_recording": "swingdrive.rig.synth",
    "build_report": "swingdrive.report.build",
}


def __getattr__(name):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value  # later look-ups find it directly
        return value
    raise AttributeError(f"module 'swingdrive' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = ["Design", "PAPER_DESIGN", "SwingdriveError", "DesignError", "ConfigError", "DataError", "__version__",
           *_LAZY]
