"""swingdrive: design and transmission-error analysis of swing-rod movable teeth drives.

Implements R. Wei, H. Jin, Y. Yi, "Research on the transmission error of swing-rod movable
teeth transmission system", Mechanics & Industry 21, 409 (2020), cited as "Wei 2020, eq. (N)",
following the project's model contract (docs/model.md).
"""

from swingdrive.exceptions import SwingdriveError, DesignError, ConfigError
from swingdrive.design import Design, PAPER_DESIGN

__version__ = "0.1.0"

__all__ = ["Design", "PAPER_DESIGN", "SwingdriveError", "DesignError", "ConfigError", "__version__"]
