"""Domain errors a user can act on.

Every error names the parameter, the value and the rule it breaks (STYLE.md). They subclass
``ValueError`` so that library callers can catch them as bad input; the CLI turns any of them
into one line on stderr and a non-zero exit code, never a traceback. A value echoed in a message
is cut (:func:`shown`, :func:`cut_message`): a 1 MB string typed by mistake never comes back whole.
"""

import re as _re

SHOWN_CHARS = 200  # characters of a value echoed in a message: a long file path whole, never a whole file
LONG_MESSAGE = 1000  # a message longer than this holds a pasted value: its long quoted runs are cut
MESSAGE_CHARS = 2000  # longest message kept whole; beyond, the middle is cut


def shown(value, limit: int = SHOWN_CHARS) -> str:
    """``repr(value)`` cut to about ``limit`` characters, saying how long it was."""
    text = repr(value)
    if len(text) <= limit:
        return text
    if isinstance(value, (str, bytes)):
        return f"{text[:limit]}... ({len(value)} characters)"
    n = len(value) if isinstance(value, (list, tuple, dict)) else len(text)
    return f"{text[:limit]}... ({n} {'items' if isinstance(value, (list, tuple, dict)) else 'characters'})"


_LONG_QUOTED = _re.compile(r"'[^'\n]{%d,}'|\"[^\"\n]{%d,}\"" % (SHOWN_CHARS + 20, SHOWN_CHARS + 20))


def cut_message(message: str) -> str:
    """``message`` with every long quoted value cut to :data:`SHOWN_CHARS` characters, and the
    whole kept below :data:`MESSAGE_CHARS` (the middle is cut)."""
    if len(message) <= LONG_MESSAGE:
        return message
    out = _LONG_QUOTED.sub(lambda m: f"{m.group(0)[:SHOWN_CHARS]}... ({len(m.group(0)) - 2} characters)", message)
    if len(out) > MESSAGE_CHARS:
        out = f"{out[:MESSAGE_CHARS - 300]} ... {out[-200:]}"
    return out


class SwingdriveError(ValueError):
    """Base class of every user-facing error of swingdrive."""

    exit_code = 2

    def __init__(self, *args):
        if len(args) == 1 and isinstance(args[0], str):
            args = (cut_message(args[0]),)
        super().__init__(*args)


class DesignError(SwingdriveError):
    """A drive design breaks a geometric or kinematic rule."""


class ConfigError(SwingdriveError):
    """A configuration file or option is malformed (unknown key, wrong type, wrong length)."""


class DataError(SwingdriveError):
    """A data file (rig recording, measured profile table) is unusable as given."""

    exit_code = 3
