"""Entry point of the ``swingdrive`` command.

Each group of subcommands lives in its own module with a ``register(subparsers)`` function that
adds its parsers and sets ``func`` on them. A user mistake (any :class:`SwingdriveError`, a
missing file) prints one line on stderr and exits non-zero; tracebacks are for bugs only.

For every command, before it runs, :func:`swingdrive.cli.guard.check_args` checks its outputs (none
may resolve to an input; see docs/reliability.md). Any ``OSError`` while it runs (disk full,
``/dev/full``, a name the file system refuses) is one line naming the path or standard output,
and the output files this run created are removed again.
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
    "swingdrive.cli.datasheet_cmds",
    "swingdrive.cli.load_cmds",
    "swingdrive.cli.explore_cmds",
)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)  # a misspelt or shortened option is an error, not a guess
        super().__init__(*args, **kwargs)

    def error(self, message):  # one line, exit 2, as for any user mistake
        self.exit(2, f"swingdrive: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``swingdrive`` argument parser with every command module's subcommands registered."""
    parser = _Parser(prog="swingdrive", description="Design and transmission-error analysis of swing-rod movable teeth drives.")
    parser.add_argument("--version", action="version", version=f"swingdrive {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMAND_MODULES:  # a broken import is a bug to see, never a silently missing command
        importlib.import_module(name).register(sub)
    return parser


def use_file_backend() -> None:
    """Draw with Matplotlib's non-interactive Agg backend: the CLI only writes figures to files.

    The backend is chosen here, at the entry point, and nowhere in the library, so that importing
    swingdrive in a notebook keeps its inline plots. Before Matplotlib is imported this only sets
    ``MPLBACKEND`` (read at its first import), so that commands that draw nothing do not pay for it.
    """
    if "matplotlib" in sys.modules:
        import matplotlib

        matplotlib.use("Agg")
    else:
        os.environ["MPLBACKEND"] = "Agg"


def main(argv=None) -> int:
    """Run the ``swingdrive`` command line ``argv`` (default ``sys.argv[1:]``) and return its exit code.

    0 on success (or the command's own code, e.g. 1 from ``allocate`` when the budget is not met);
    2 (3 for unusable data files) on a user error, printed as one line on stderr; 2 with no
    command; 141 when the reader of stdout has gone; 130 on Ctrl-C. A misspelt option or a bad
    option value found while parsing raises ``SystemExit(2)`` (argparse), ``--version`` ``SystemExit(0)``.
    """
    from swingdrive.cli.guard import check_args, option_names
    from swingdrive.io.safe_write import describe_os_error

    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    use_file_backend()
    fresh = []  # outputs this run creates: removed again if a write fails half-way
    stdout = sys.stdout
    watched = sys.stdout = _WatchedStream(stdout)
    try:
        fresh = check_args(args, argv)  # every output checked before any work (guard.py)
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # a full disk behind `> file` is reported here, not at interpreter exit
        return code
    except SwingdriveError as exc:
        _remove_partial(fresh)  # e.g. a Monte Carlo that fails after its CSV was begun
        print(f"swingdrive: error: {option_names(str(exc), argv)}", file=sys.stderr)
        return exc.exit_code
    except BrokenPipeError:  # e.g. `swingdrive ... | head`: the reader has gone, which is not an error of ours
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 (keep the interpreter from failing at exit)
        except OSError:
            pass
        return 141
    except OSError as exc:  # a read or write the system refused: one line naming the path and the reason
        _remove_partial(fresh)
        print(f"swingdrive: error: {describe_os_error(exc, _failed_output(exc, args, watched))}", file=sys.stderr)
        return 2
    except RecursionError:  # a pathologically nested input the readers did not catch
        print("swingdrive: error: the input is nested too deeply to read", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        _remove_partial(fresh)
        print("swingdrive: interrupted", file=sys.stderr)
        return 130
    finally:
        if sys.stdout is watched:
            sys.stdout = stdout if not watched.failed else sys.stdout
        if watched.failed:
            _silence_stdout()


class _WatchedStream:
    """stdout, remembering whether a write to it failed (a path-less OSError is then stdout's)."""

    def __init__(self, stream):
        self._stream, self.failed = stream, False

    def write(self, text):
        try:
            return self._stream.write(text)
        except OSError:
            self.failed = True
            raise

    def flush(self):
        try:
            return self._stream.flush()
        except OSError:
            self.failed = True
            raise

    def __getattr__(self, name):
        return getattr(self._stream, name)


def _remove_partial(paths) -> None:
    """Delete the regular files this run created before a failure (never a file that existed before)."""
    for p in paths:
        try:
            if p.is_file():
                p.unlink()
        except OSError:
            pass


def _failed_output(exc, args, watched) -> str:
    """What a path-less OSError was writing: standard output if a write to it failed, else the outputs."""
    if exc.filename is not None:
        return ""
    if watched.failed:
        return "standard output"
    from swingdrive.cli.guard import outputs_of

    outs = [f"{opt}={text}" for opt, text, _ in outputs_of(args)]
    return " or ".join(outs) if outs else "a file"


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush does not fail a second time."""
    try:
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115
    except OSError:
        pass


if __name__ == "__main__":
    sys.exit(main())
