"""Reading and writing files without surprises: every failure is a :class:`~fishocp.core.errors.ConfigError` naming the path.

* :func:`read_text` reads a regular, bounded, UTF-8 file (a directory, a device, a
  symlink loop, a binary or huge file is refused with the reason);
* :func:`check_output_path` says, before any work is done, whether a path can be
  written: its folder exists, it is not a folder or a device, and its extension
  is one the writer knows;
* :func:`write_atomic` writes through a temporary file in the same folder and
  renames it over the target, so a failed write never leaves a half file and
  never replaces a good one.
"""
from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, BinaryIO

from .errors import ConfigError

__all__ = ["MAX_INPUT_BYTES", "read_text", "check_output_path", "write_atomic", "describe_os_error"]

MAX_INPUT_BYTES = 16 * 1024 * 1024
"""Largest problem file or solver profile read, bytes (the seed's largest file is a few kB)."""


def describe_os_error(exc: OSError) -> str:
    """The operating system's reason, without the path (the caller names it)."""
    return exc.strerror or type(exc).__name__


def read_text(path: str | Path, what: str = "file", max_bytes: int = MAX_INPUT_BYTES) -> str:
    """The text of a regular UTF-8 file of at most ``max_bytes``.

    Raises
    ------
    ConfigError
        Missing, a directory or a device, unreadable, a symlink loop, too large, or not UTF-8.
    """
    path = Path(path)
    try:
        info = path.stat()
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file (a {what} was expected there)") from None
    except OSError as exc:  # ELOOP (symlink loop), EACCES, ENAMETOOLONG, ...
        raise ConfigError(f"{path}: cannot read the {what}: {describe_os_error(exc)}") from None
    except ValueError as exc:  # an embedded NUL byte
        raise ConfigError(f"{path!r}: not a valid path: {exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise ConfigError(f"{path}: is a directory, not a {what}")
    if not stat.S_ISREG(info.st_mode):
        raise ConfigError(f"{path}: is not a regular file (a device, socket or pipe), not a {what}")
    if info.st_size > max_bytes:
        raise ConfigError(f"{path}: {info.st_size} bytes is too large for a {what} (at most {max_bytes})")
    try:
        with path.open("rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the {what}: {describe_os_error(exc)}") from None
    if len(data) > max_bytes:
        raise ConfigError(f"{path}: too large for a {what} (more than {max_bytes} bytes)")
    if b"\x00" in data:
        raise ConfigError(f"{path}: is a binary file (NUL bytes), not a {what}")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte {exc.start}: {data[exc.start:exc.start + 1]!r})") from None


def check_output_path(path: str | Path, what: str = "output", extensions: Iterable[str] | None = None) -> Path:
    """Refuse a path that cannot be written, before any work is done.

    Parameters
    ----------
    path
        The file to write (written exactly there, never renamed).
    what
        What is written, for messages (``"figure"``, ``"trajectory"``).
    extensions
        Accepted suffixes, lower case without the dot (``None``: any).

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    ConfigError
        The folder is missing or not a folder, the path is a folder or a device, or the
        extension is not accepted.
    """
    path = Path(path)
    text = str(path)
    if not text or text.endswith(("/", os.sep)):
        raise ConfigError(f"{text!r}: a {what} needs a file name, not a folder")
    if "\x00" in text:
        raise ConfigError(f"{text!r}: not a valid path (NUL byte)")
    try:
        info = path.stat()
    except FileNotFoundError:
        info = None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write the {what}: {describe_os_error(exc)}") from None
    if info is not None:
        if stat.S_ISDIR(info.st_mode):
            raise ConfigError(f"{path}: is a directory; give a file name for the {what}")
        if not stat.S_ISREG(info.st_mode):
            raise ConfigError(f"{path}: is not a regular file (a device, socket or pipe); the {what} is not written there")
    if extensions is not None:
        allowed = sorted({e.lower().lstrip(".") for e in extensions})
        suffix = path.suffix.lower().lstrip(".")
        if suffix not in allowed:
            got = f"extension {path.suffix!r}" if path.suffix else "no extension"
            raise ConfigError(f"{path}: {got}; a {what} file must end in one of {', '.join('.' + e for e in allowed)}")
    parent = path.parent
    try:
        pinfo = parent.stat()
    except FileNotFoundError:
        raise ConfigError(f"{path}: the folder {parent} does not exist; the {what} is not written") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot use the folder {parent}: {describe_os_error(exc)}") from None
    if not stat.S_ISDIR(pinfo.st_mode):
        raise ConfigError(f"{path}: {parent} is not a folder; the {what} is not written")
    return path


def write_atomic(path: str | Path, write: Callable[[BinaryIO], Any], what: str = "output",
                 extensions: Iterable[str] | None = None) -> Path:
    """Write ``path`` through a temporary file in its folder, then rename it over ``path``.

    ``write(fh)`` writes the content to the open binary file ``fh``.  On any failure
    the temporary file is removed and ``path`` is left as it was.

    Raises
    ------
    ConfigError
        :func:`check_output_path` refuses the path, or writing or renaming failed
        (disk full, permission, a read-only file system).
    """
    path = check_output_path(path, what, extensions)
    tmp: str | None = None
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        if path.exists():  # keep the target's permissions
            with contextlib.suppress(OSError):
                os.chmod(tmp, stat.S_IMODE(path.stat().st_mode))
        else:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write the {what}: {describe_os_error(exc)}") from None
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
    return path
