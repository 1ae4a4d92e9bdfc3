"""Checks the CLI entry point applies to every command before it runs (any command, present or future).

* Every output option (``--out``, ``--csv``, ``--plot``, ...; :data:`OUTPUT_OPTIONS`) is checked by
  :func:`swingdrive.io.safe_write.check_output` against every input the command reads: the
  positional config or recording, ``--config``, ``--recording`` (:data:`INPUT_OPTIONS`) and the
  files a TOML config names (a measured WG profile ``table``), so that no input is ever overwritten.
  Two outputs naming one file are refused too.
* A library argument named in a message is renamed to the option the user typed
  (``step_deg=...`` -> ``--step-deg=...``) when that option was given (:func:`option_names`).

A command with a folder output declares it with ``parser.set_defaults(output_folders=("out",))``.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

from swingdrive.io.safe_write import check_output, same_file

# argparse destinations that name a file the command writes / reads
OUTPUT_OPTIONS = ("out", "csv", "plot", "pdf_out", "html", "json_out", "out_dir", "save", "output")
INPUT_OPTIONS = ("config", "file", "recording", "files", "recordings", "input", "table", "reference", "hysteresis", "spec",
                 "requirement", "front")
INPUT_FOLDERS = ("front",)  # inputs that are folders (report --front: an optimize --out folder); their files are inputs
FOLDER_OUTPUTS = {"paper": ("out",), "optimize": ("out",)}  # commands whose --out is a folder
REFERENCE_KEYS = ("table", "file", "path", "recording")  # keys of a TOML config whose text value is a file it reads


def _option(dest: str, positional: bool) -> str:
    return dest if positional else "--" + dest.replace("_", "-")


def _config_references(path) -> list:
    """Files a TOML config names (``table = "wg.csv"``), resolved against the config's folder."""
    try:
        if os.path.getsize(path) > 10 * 2**20 or not os.path.isfile(path):
            return []
        import tomllib

        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except (OSError, ValueError, RecursionError):
        return []  # the command's own reader reports an unreadable config
    out, stack, base = [], [(data, "")], Path(path).parent
    while stack:
        node, where = stack.pop()
        if isinstance(node, dict):
            for k, v in node.items():
                if k in REFERENCE_KEYS and isinstance(v, str) and v:
                    out.append((f"{where}{k} of {path}", base / v))
                elif isinstance(v, (dict, list)) and len(stack) < 10_000:
                    stack.append((v, f"{where}{k}."))
        elif isinstance(node, list):
            stack.extend((v, where) for v in node if isinstance(v, (dict, list)))
    return out


def inputs_of(args) -> list:
    """``(option, path)`` of every file the parsed command reads."""
    inputs = []
    for dest in INPUT_OPTIONS:
        value = getattr(args, dest, None)
        values = value if isinstance(value, (list, tuple)) else [value]
        for v in values:
            if isinstance(v, (str, os.PathLike)) and os.fspath(v):
                opt = dest if dest in ("config", "file", "files") and not _given(f"--{dest}") else _option(dest, False)
                inputs.append((opt, os.fspath(v)))
                if dest in INPUT_FOLDERS and os.path.isdir(v):
                    inputs.extend((f"{opt} {f.name}", str(f)) for f in sorted(Path(v).iterdir()) if f.is_file())
                if dest == "config" or str(v).lower().endswith(".toml"):
                    inputs.extend(_config_references(os.fspath(v)))
    return inputs


_ARGV: list = []


def _given(option: str) -> bool:
    return any(a == option or a.startswith(option + "=") for a in _ARGV)


def outputs_of(args) -> list:
    """``(option, text, is_folder)`` of every output the parsed command will write."""
    folders = set(getattr(args, "output_folders", ()) or ()) | set(FOLDER_OUTPUTS.get(getattr(args, "command", None), ()))
    outs = []
    for dest in OUTPUT_OPTIONS:
        value = getattr(args, dest, None)
        if value is None or isinstance(value, bool):
            continue
        if isinstance(value, (str, os.PathLike)):
            outs.append((_option(dest, False), os.fspath(value), dest in folders))
    if getattr(args, "pdf", None) is True:  # report --pdf: the PDF next to the HTML
        for opt, text, _ in list(outs):
            if opt == "--out" and text.strip():
                outs.append(("--pdf", str(Path(text).with_suffix(".pdf")), False))
    return outs


def check_args(args, argv=None) -> list:
    """Check every output of ``args`` (see the module docstring); return the outputs that do not exist yet."""
    global _ARGV
    _ARGV = list(sys.argv[1:] if argv is None else argv)
    inputs = inputs_of(args)
    fresh, seen = [], []
    for opt, text, folder in outputs_of(args):
        path = check_output(text, opt, inputs=inputs, folder=folder)
        for other_opt, other in seen:
            if same_file(other, path) and not folder:
                from swingdrive.exceptions import ConfigError, shown

                raise ConfigError(f"{opt}={shown(text)}: names the same file as {other_opt}; give each output its own file")
        seen.append((opt, path))
        if not folder and not path.exists():
            fresh.append(path)
    return fresh


_LEADING_NAME = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?==|:| )")
# library parameters whose option is not the parameter's name with dashes (e.g. ``rated_torque_Nm``)
OPTION_ALIASES = {"rated_torque_Nm": "--rated-torque", "thresholds_Nm": "--thresholds", "out_dir": "--out",
                  "params": "--param", "fmt": "--format"}


def option_names(message: str, argv=None) -> str:
    """``message`` with a leading library argument renamed to the option the user gave, e.g.
    ``gap_factor=-1: ...`` -> ``--gap-factor=-1: ...`` when ``--gap-factor`` is on the command line."""
    argv = list(sys.argv[1:] if argv is None else argv)
    m = _LEADING_NAME.match(message)
    if not m:
        return message
    option = OPTION_ALIASES.get(m.group(1), "--" + m.group(1).replace("_", "-"))
    if any(a == option or a.startswith(option + "=") for a in argv):
        return option + message[m.end(1):]
    return message
