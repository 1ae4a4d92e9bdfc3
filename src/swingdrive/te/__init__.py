"""Transmission error: the six component errors, three models, three ways to combine the teeth.

Wei 2020, sects 3-5; MODEL.md sects 5-7.
"""

from swingdrive.te.api import MODELS, Influence, TEResult, influence_matrix, ring_revolution, transmission_error
from swingdrive.te.combine import COMBINES
from swingdrive.te.errors import (
    ERROR_GROUPS,
    ErrorSet,
    WGProfileError,
    paper_errors,
    parameter_groups,
    parameter_names,
)

__all__ = [
    "COMBINES", "ERROR_GROUPS", "ErrorSet", "Influence", "MODELS", "TEResult", "WGProfileError",
    "influence_matrix", "paper_errors", "parameter_groups", "parameter_names",
    "ring_revolution", "transmission_error",
]
