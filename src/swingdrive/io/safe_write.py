"""Output paths that cannot destroy an input, and write failures reported in one line.

A user who types ``--csv cfg.toml`` (or an output that is a link to the recording) must not lose
the input: every output path is checked *before any work* against every file the command reads,
after resolving links, hard links included (:func:`same_file`). An output path is also checked
for what would otherwise fail only after minutes of computing: empty text, a trailing ``/``, a
name longer than the file system allows, a folder that does not exist, a location where no file
can be created. :func:`check_output` does all of it and raises :class:`ConfigError` naming the
option, the value (cut if long) and the rule.

A write that fails anyway (disk full, ``/dev/full``, a device gone) is an :class:`OSError`;
:func:`describe_os_error` turns it into the one line the CLI prints.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

from swingdrive.exceptions import ConfigError, shown


def _stat(path: str):
    """``os.stat`` or ``None`` if the path does not exist; other errors (name too long, ...) propagate."""
    try:
        return os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None


def same_file(a, b) -> bool:
    """True if the paths ``a`` and ``b`` name one file (links resolved; hard links by device and inode)."""
    try:
        sa, sb = _stat(os.fspath(a)), _stat(os.fspath(b))
    except OSError:
        sa = sb = None
    if sa is not None and sb is not None:
        return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)
    return os.path.realpath(os.fspath(a)) == os.path.realpath(os.fspath(b))


def check_output(text, name: str, *, inputs=(), folder: bool = False, suffixes=None) -> Path:
    """An output path, checked before any work is done.

    Parameters
    ----------
    text : str or Path
        The path as the user typed it.
    name : str
        The option the user typed (``--csv``), named in every message.
    inputs : sequence of (str, path)
        ``(option, path)`` of every file the command reads; an output naming one of them is refused.
    folder : bool
        The output is a folder (created if missing) rather than a file.
    suffixes : sequence of str, optional
        Allowed file name endings (case-insensitive).

    Returns
    -------
    Path

    Raises
    ------
    ConfigError
        For an empty path, a trailing ``/`` on a file, a NUL byte, a name too long, an existing
        folder where a file is expected (or a file where a folder is), a missing parent folder, a
        location where nothing can be created, or a path that resolves to an input file.
        Nothing is left behind: an existing file is not touched.
    """
    text = os.fspath(text)
    if not isinstance(text, str) or not text.strip():
        raise ConfigError(f"{name}={shown(text)}: must name a {'folder' if folder else 'file'} (got an empty path)")
    if "\x00" in text:
        raise ConfigError(f"{name}={shown(text)}: a path cannot hold a NUL byte")
    if not folder and text.endswith(("/", os.sep)):
        raise ConfigError(f"{name}={shown(text)}: ends in '/', expected a file name, not a folder")
    try:
        st = _stat(text)
        parent_st = _stat(os.path.dirname(os.path.abspath(text)))
    except OSError as exc:
        if exc.errno == errno.ENAMETOOLONG:
            raise ConfigError(f"{name}={shown(text)}: the file name is too long for the file system "
                              f"({max(len(p.encode()) for p in Path(text).parts)} bytes in one name, "
                              f"{len(text.encode())} in all)") from None
        raise ConfigError(f"{name}={shown(text)}: cannot use this path ({exc.strerror or exc})") from None
    for option, path in inputs:
        if path is not None and same_file(text, path):
            raise ConfigError(f"{name}={shown(text)}: is an input of this command ({option} {shown(str(path))}); "
                              f"refusing to overwrite an input, choose another output")
    path = Path(text)
    if folder:
        if st is not None and not os.path.isdir(text):
            raise ConfigError(f"{name}={shown(text)}: exists and is not a folder")
        return path
    if st is not None and os.path.isdir(text):
        raise ConfigError(f"{name}={shown(text)}: is a directory, expected a file path")
    if parent_st is None or not os.path.isdir(os.path.dirname(os.path.abspath(text))):
        raise ConfigError(f"{name}={shown(text)}: the folder {shown(str(path.parent))} does not exist")
    if suffixes and not path.name.lower().endswith(tuple(s.lower() for s in suffixes)):
        raise ConfigError(f"{name}={shown(text)}: the file name must end in one of {', '.join(suffixes)}")
    if st is not None:
        if not os.access(text, os.W_OK):
            raise ConfigError(f"{name}={shown(text)}: cannot write the file (permission denied)")
    else:
        try:
            fd = os.open(text, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except OSError as exc:
            raise ConfigError(f"{name}={shown(text)}: cannot write the file ({exc.strerror or exc})") from None
        os.close(fd)
        os.unlink(text)
    return path


def describe_os_error(exc: OSError, what: str = "") -> str:
    """One line for a failed read or write: the path (or ``what``) and the system's reason."""
    reason = exc.strerror or (str(exc.args[0]) if exc.args else type(exc).__name__)
    if exc.filename is None:
        return f"{what or 'output'}: cannot write ({reason})"
    where = shown(os.fsdecode(exc.filename)) if not isinstance(exc.filename, int) else f"file descriptor {exc.filename}"
    if exc.filename2 is not None:
        where += f" -> {shown(os.fsdecode(exc.filename2))}"
    return f"{where}: {reason}"
