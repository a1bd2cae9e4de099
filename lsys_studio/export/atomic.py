"""Atomic file replacement: an existing output is replaced only by a completely written new file.

The new content goes to a temporary file in the target's directory (same file system, so ``os.replace``
is atomic), is flushed and fsynced, and only then renamed over the target. On any error the temporary
file is removed and the old output is left untouched.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator
from typing import IO

from lsys_studio.errors import UsageError

__all__ = ["atomic_path", "atomic_write", "check_output", "check_output_folder"]


def check_output(path: str | os.PathLike | None, what: str = "file") -> str | None:
    """Refuse, before any work, an output ``path`` that cannot be written: its folder is missing, or it
    is itself a folder. Returns ``path`` (None stays None) so a caller can check and assign at once."""
    if path is None:
        return None
    text = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(text))
    if not os.path.isdir(folder):
        where = "is a file, not a folder" if os.path.exists(folder) else "does not exist"
        raise UsageError(f"cannot write {what} {text}: folder {folder} {where}")
    if os.path.isdir(text):
        raise UsageError(f"cannot write {what} {text}: it is a folder")
    if not os.access(folder, os.W_OK):
        raise UsageError(f"cannot write {what} {text}: folder {folder} is not writable")
    return text


def check_output_folder(path: str | os.PathLike, what: str = "folder") -> str:
    """Refuse, before any work, an output folder that cannot be made: its parent folder is missing (as
    :func:`check_output` refuses a file there), or ``path`` is an existing file."""
    text = os.fspath(path)
    if os.path.exists(text) and not os.path.isdir(text):
        raise UsageError(f"cannot write {what} {text}: it is a file, not a folder")
    if not os.path.isdir(text):
        check_output(text, what)
    elif not os.access(text, os.W_OK):
        raise UsageError(f"cannot write {what} {text}: it is not writable")
    return text


def _final_mode(path: str) -> int:
    """Keep an existing file's permissions; a new file gets the usual 0666 minus the umask."""
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def _fsync_dir(directory: str) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, require_data: bool = True) -> Iterator[str]:
    """Yield a temporary path beside ``path`` (same extension, for tools that look at it) for a writer
    (music21, fluidsynth) to fill; on success it is fsynced and renamed over ``path``. With
    ``require_data``, an empty or missing result is an error (a tool that failed quietly)."""
    target = os.path.abspath(os.fspath(path))
    directory, name = os.path.split(target)
    ext = os.path.splitext(name)[1]
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{name}.", suffix=f".tmp{ext}")
    except OSError as exc:  # name the file the caller asked for, never the temporary one
        check_output(target)
        raise OSError(f"cannot write {target}: {exc.strerror or exc}") from None
    os.close(fd)
    try:
        yield tmp
        if not os.path.isfile(tmp) or (require_data and os.path.getsize(tmp) == 0):
            raise OSError(f"writing {target} produced no data")
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, _final_mode(target))
        os.replace(tmp, target)
        _fsync_dir(directory)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "wb", encoding: str | None = None) -> Iterator[IO]:
    """Open a temporary file beside ``path`` for writing; on success it replaces ``path`` atomically."""
    if mode not in ("w", "wb", "wt"):
        raise ValueError(f"atomic_write mode must be 'w', 'wt' or 'wb', not {mode!r}")
    with atomic_path(path, require_data=False) as tmp, open(tmp, mode, encoding=encoding) as f:
        yield f
        f.flush()
