"""Domain errors a user can act on.

Every error names the parameter, the value and the rule it breaks (STYLE.md). They subclass
``ValueError`` so that library callers can catch them as bad input; the CLI turns any of them
into one line on stderr and a non-zero exit code, never a traceback.
"""


class SwingdriveError(ValueError):
    """Base class of every user-facing error of swingdrive."""

    exit_code = 2


class DesignError(SwingdriveError):
    """A drive design breaks a geometric or kinematic rule."""


class ConfigError(SwingdriveError):
    """A configuration file or option is malformed (unknown key, wrong type, wrong length)."""


class DataError(SwingdriveError):
    """A data file (rig recording, measured profile table) is unusable as given."""

    exit_code = 3
