"""The configuration layer: TOML files and tables into the typed objects the library takes.

One file describes a drive and what is wrong with it (``[design]``, ``[errors]``, ``[tolerances]``,
``[rig]``, ``[load]``, ``[report]``). Every key is checked here; :mod:`swingdrive.te`,
:mod:`swingdrive.analysis` and :mod:`swingdrive.load` take the parsed objects and never read a file
or a table.
"""

from swingdrive.config.core import (
    MAX_CONFIG_BYTES,
    MAX_NESTING,
    SECTIONS,
    Config,
    design_from_table,
    load_config,
    loads_config,
    parse_config,
    validate_config,
)
from swingdrive.config.errors import errors_from_table, paper_error_table, read_profile_table
from swingdrive.config.load import load_spec_from_table
from swingdrive.config.rig import RIG_KEYS, rig_from_options
from swingdrive.config.tolerances import default_tolerance_table, tolerances_from_table

__all__ = [
    "MAX_CONFIG_BYTES", "MAX_NESTING", "RIG_KEYS", "SECTIONS", "Config", "default_tolerance_table", "design_from_table",
    "errors_from_table", "load_config", "load_spec_from_table", "loads_config", "paper_error_table", "parse_config",
    "read_profile_table", "rig_from_options", "tolerances_from_table", "validate_config",
]
