"""Checks of the paths a command reads and writes, made before any work starts.

Each check looks at the path with ``os.stat`` only (it never opens it, so a FIFO cannot block)
and raises :class:`~.errors.PathError` with one line naming the option and the path.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import PathError


def kind(path: str | Path) -> str | None:
    """'folder', 'file', 'character device', 'block device', 'FIFO', 'socket', or None if it does not exist."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise PathError(f"{path}: {exc.strerror or exc}") from None
    if stat.S_ISDIR(mode):
        return "folder"
    if stat.S_ISREG(mode):
        return "file"
    if stat.S_ISCHR(mode):
        return "character device"
    if stat.S_ISBLK(mode):
        return "block device"
    if stat.S_ISFIFO(mode):
        return "FIFO"
    return "socket" if stat.S_ISSOCK(mode) else "special file"


def check_input(path: str | Path, what: str, suffixes: tuple[str, ...] = ()) -> str:
    """A folder, or a regular file ending in one of ``suffixes``; returns its kind ('folder' or 'file').
    ``what`` names the option ('' for a positional argument)."""
    name = f"{what} {path}" if what else str(path)
    k = kind(path)
    if k is None:
        raise PathError(f"{name}: no such file or folder")
    if k == "folder":
        return k
    if k == "file" and suffixes and Path(path).suffix in suffixes:
        return k
    expected = "a folder" + (f" or a {' or '.join(suffixes)} file" if suffixes else "")
    raise PathError(f"{name}: a {k}, not {expected}")

