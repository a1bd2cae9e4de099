"""Atomic file replacement: an existing output is replaced only by a completely written new file.

The new content goes to a temporary file in the target's directory (same file system, so ``os.replace``
is atomic), is flushed and fsynced, and only then renamed over the target. On any error the temporary
file is removed and the old output is left untouched. The writer holds an ``flock`` on its temporary file,
so one left by a killed process (SIGKILL) is recognised as stale and removed by the next write of that file.

Inside :func:`output_group` every file is renamed into place only when all of them are written, so a
command writing ``x.mid`` and ``x.musicxml`` leaves neither when the second fails. :func:`check_paths`
refuses, before any work, an output that is one of the inputs or two outputs on one path.
"""

from __future__ import annotations

import contextlib
import contextvars
import fcntl
import glob
import os
import stat
import tempfile
from collections.abc import Iterable, Iterator
from typing import IO

from lsys_studio.errors import UsageError

__all__ = ["atomic_path", "atomic_write", "check_output", "check_output_folder", "check_paths", "output_group",
           "outside_group", "remove_stale_temporaries"]

# (temporary, target, directory, fd holding the temporary's lock) of the files an output_group will commit
_GROUP: contextvars.ContextVar[list | None] = contextvars.ContextVar("atomic_output_group", default=None)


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


def _identity(path: str) -> tuple:
    """What makes two names one file: device and inode when it exists (hard and symbolic links), else
    the resolved absolute path."""
    try:
        st = os.stat(path)
        return ("inode", st.st_dev, st.st_ino)
    except OSError:
        return ("path", os.path.normcase(os.path.realpath(path)))


def check_paths(inputs: Iterable[str | os.PathLike | None],
                outputs: Iterable[tuple[str | os.PathLike | None, str]]) -> None:
    """Refuse, before any work, an output that is one of the ``inputs`` (the program or music file a
    command reads) or two outputs on one path; ``outputs`` are (path or None, what it is) pairs. Each
    output is also checked by :func:`check_output`. The same file under another name counts."""
    seen_in = {_identity(os.fspath(p)): os.fspath(p) for p in inputs if p is not None}
    seen_out: dict[tuple, tuple[str, str]] = {}
    for path, what in outputs:
        if path is None:
            continue
        text = check_output(path, what)
        key = _identity(text)
        if key in seen_in:
            raise UsageError(f"cannot write {what} {text}: it is the input {seen_in[key]}, which would be "
                             "overwritten; choose another output name")
        if key in seen_out:
            other, other_what = seen_out[key]
            raise UsageError(f"cannot write {what} {text}: the {other_what} goes to the same file ({other}); "
                             "give each output its own name")
        seen_out[key] = (text, what)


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


def _temporaries(directory: str, name: str, ext: str) -> list[str]:
    """The temporary files :func:`atomic_path` makes for ``name`` (``.NAME.XXXXXXXX.tmpEXT``)."""
    pattern = os.path.join(glob.escape(directory), f".{glob.escape(name)}.{'[!.]' * 8}.tmp{glob.escape(ext)}")
    return glob.glob(pattern, include_hidden=True)


def remove_stale_temporaries(path: str | os.PathLike) -> int:
    """Remove the temporaries a killed writer left beside ``path``: those whose lock nobody holds (a
    running writer's is held until it finishes). Returns how many were removed."""
    target = os.path.abspath(os.fspath(path))
    directory, name = os.path.split(target)
    removed = 0
    for tmp in _temporaries(directory, name, os.path.splitext(name)[1]):
        try:
            fd = os.open(tmp, os.O_RDONLY | os.O_NOFOLLOW)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            continue  # a live writer holds it
        else:
            with contextlib.suppress(OSError):
                if os.path.samestat(os.fstat(fd), os.lstat(tmp)):
                    os.unlink(tmp)
                    removed += 1
        finally:
            os.close(fd)
    return removed


def _discard(tmp: str, fd: int) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(tmp)
    os.close(fd)


@contextlib.contextmanager
def output_group() -> Iterator[None]:
    """Commit every :func:`atomic_path` inside together: the files are renamed into place only when the
    block ends without error; otherwise every one is removed and no target changes."""
    if _GROUP.get() is not None:  # nested: the outer group commits
        yield
        return
    pending: list = []
    token = _GROUP.set(pending)
    try:
        yield
    except BaseException:
        for tmp, _target, _directory, fd in pending:
            _discard(tmp, fd)
        raise
    finally:
        _GROUP.reset(token)
    for i, (tmp, target, directory, fd) in enumerate(pending):
        try:
            os.replace(tmp, target)
        except BaseException:
            for later in pending[i:]:
                _discard(later[0], later[3])
            raise
        os.close(fd)
        _fsync_dir(directory)


@contextlib.contextmanager
def outside_group() -> Iterator[None]:
    """Write files at once even inside an :func:`output_group`: a writer's own intermediate files (the
    MIDI file FluidSynth reads) must exist before the group ends."""
    token = _GROUP.set(None)
    try:
        yield
    finally:
        _GROUP.reset(token)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, require_data: bool = True) -> Iterator[str]:
    """Yield a temporary path beside ``path`` (same extension, for tools that look at it) for a writer
    (music21, fluidsynth) to fill; on success it is fsynced and renamed over ``path`` (at the end of the
    enclosing :func:`output_group`, if any). With ``require_data``, an empty or missing result is an
    error (a tool that failed quietly)."""
    target = os.path.abspath(os.fspath(path))
    directory, name = os.path.split(target)
    ext = os.path.splitext(name)[1]
    remove_stale_temporaries(target)
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{name}.", suffix=f".tmp{ext}")
    except OSError as exc:  # name the file the caller asked for, never the temporary one
        check_output(target)
        raise OSError(f"cannot write {target}: {exc.strerror or exc}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # held until renamed or removed: a lock nobody holds marks it stale
        yield tmp
        if not os.path.isfile(tmp) or (require_data and os.path.getsize(tmp) == 0):
            raise OSError(f"writing {target} produced no data")
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, _final_mode(target))
    except BaseException:
        _discard(tmp, fd)
        raise
    group = _GROUP.get()
    if group is not None:
        group.append((tmp, target, directory, fd))
        return
    try:
        os.replace(tmp, target)
    except BaseException:
        _discard(tmp, fd)
        raise
    os.close(fd)
    _fsync_dir(directory)


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "wb", encoding: str | None = None) -> Iterator[IO]:
    """Open a temporary file beside ``path`` for writing; on success it replaces ``path`` atomically."""
    if mode not in ("w", "wb", "wt"):
        raise ValueError(f"atomic_write mode must be 'w', 'wt' or 'wb', not {mode!r}")
    with atomic_path(path, require_data=False) as tmp, open(tmp, mode, encoding=encoding) as f:
        yield f
        f.flush()
