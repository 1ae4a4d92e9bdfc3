"""Entry point of the ``swingdrive`` command.

Each group of subcommands lives in its own module with a ``register(subparsers)`` function that
adds its parsers and sets ``func`` on them. A user mistake (any :class:`SwingdriveError`, a
missing file) prints one line on stderr and exits non-zero; tracebacks are for bugs only.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from swingdrive import __version__
from swingdrive.exceptions import SwingdriveError

COMMAND_MODULES = (
    "swingdrive.cli.design_cmds",
    "swingdrive.cli.te_cmds",
    "swingdrive.cli.tolerance_cmds",
    "swingdrive.cli.rig_cmds",
    "swingdrive.cli.report_cmds",
    "swingdrive.cli.load_cmds",
)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)  # a misspelt or shortened option is an error, not a guess
        super().__init__(*args, **kwargs)

    def error(self, message):  # one line, exit 2, as for any user mistake
        self.exit(2, f"swingdrive: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="swingdrive", description="Design and transmission-error analysis of swing-rod movable teeth drives.")
    parser.add_argument("--version", action="version", version=f"swingdrive {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        module.register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except SwingdriveError as exc:
        print(f"swingdrive: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError) as exc:
        where = f"{exc.filename}: {exc.strerror}" if exc.filename is not None and exc.strerror else str(exc)
        print(f"swingdrive: error: {where}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `swingdrive ... | head`: the reader has gone, which is not an error of ours
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 (keep the interpreter from failing at exit)
        except OSError:
            pass
        return 141
    except KeyboardInterrupt:
        print("swingdrive: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
