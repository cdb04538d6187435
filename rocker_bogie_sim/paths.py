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


def _writable_folder(folder: Path, what: str, path: str | Path) -> None:
    """Whether a file can really be made in ``folder`` (a probe file, removed at once: permission bits,
    read-only mounts and pseudo file systems all answer, for root too)."""
    import tempfile

    try:
        fd, probe = tempfile.mkstemp(prefix=".write-check-", dir=folder)
    except OSError as exc:
        raise PathError(f"{what} {path}: cannot write in '{folder}': {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(probe)


def _existing_parent(path: Path, what: str, original: str | Path) -> Path:
    """The nearest existing ancestor of ``path``, which must be a folder."""
    parent = path.parent
    while kind(parent) is None and parent != parent.parent:
        parent = parent.parent
    k = kind(parent)
    if k != "folder":
        raise PathError(f"{what} {original}: '{parent}' is a {k}, not a folder")
    return parent


def check_output_dir(path: str | Path, what: str, empty: bool = False) -> None:
    """A folder to be written (made if missing): not a file or device, writable; ``empty``: absent or empty."""
    p = Path(path)
    k = kind(p)
    if k is None:
        _writable_folder(_existing_parent(p, what, path), what, path)
        return
    if k != "folder":
        raise PathError(f"{what} {path}: a {k}, not a folder")
    if empty and any(p.iterdir()):
        raise PathError(f"{what} {path}: exists and is not empty")
    _writable_folder(p, what, path)


def check_output_file(path: str | Path, what: str, suffixes: tuple[str, ...] = ()) -> None:
    """A file to be written: a name ending in one of ``suffixes``, in a folder that exists and can be
    written; if it exists, a regular file that can be written (not a folder, a device or a FIFO)."""
    p = Path(path)
    if suffixes and p.suffix.lower() not in suffixes:
        raise PathError(f"{what} {path}: use a {', '.join(suffixes[:-1])}{' or ' if len(suffixes) > 1 else ''}"
                        f"{suffixes[-1]} file name")
    parent = p.parent
    pk = kind(parent)
    if pk is None:
        raise PathError(f"{what} {path}: folder '{parent}' does not exist")
    if pk != "folder":
        raise PathError(f"{what} {path}: '{parent}' is a {pk}, not a folder")
    k = kind(p)
    if k is not None and k != "file":
        raise PathError(f"{what} {path}: a {k}, not a file")
    if k == "file" and not os.access(p, os.W_OK):
        raise PathError(f"{what} {path}: the file cannot be written (read-only)")
    _writable_folder(parent, what, path)
