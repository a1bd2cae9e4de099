"""The per-user cache folder: what one process computed that a later one may reuse (the machine code numba
compiled for a generated cell kernel, the melodies a Markov model learned from a score file).

Every entry is named by a hash of all it depends on (its inputs' bytes, the code and library versions that
made it), so a changed input is a new name, never a stale read. Each kind of entry is a folder of at most
:data:`KEEP` entries; the oldest are removed. A folder that cannot be made or written
means only that nothing is reused. ``LSYS_STUDIO_CACHE`` names another folder, or ``off`` for none;
else ``$XDG_CACHE_HOME/lsys-studio`` or ``~/.cache/lsys-studio``.

Import-free on purpose (below every layer): the engine's lowest layers may use it. It has its own small
atomic write (a temporary file renamed into place) as :mod:`lsys_studio.export.atomic` lies above them.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["ENV", "KEEP", "MAX_ENTRY_BYTES", "digest", "folder", "locked", "prune", "read", "write"]

ENV = "LSYS_STUDIO_CACHE"
KEEP = 256  # entries of one kind kept (a few MB of kernels, a few KB of melodies each)
MAX_ENTRY_BYTES = 16 * 1024 * 1024  # an entry larger than this is never read back (a damaged or foreign file)


def _root() -> Path | None:
    given = os.environ.get(ENV)
    if given is not None:
        return None if given.strip().lower() in ("", "off", "0", "none") else Path(given).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "lsys-studio"


def folder(kind: str) -> Path | None:
    """The folder of entries of ``kind`` (made if missing), or None when caching is off or it cannot be written."""
    root = _root()
    if root is None:
        return None
    path = root / kind
    try:
        path.mkdir(parents=True, exist_ok=True, mode=0o700)
    except OSError:
        return None
    return path if os.access(path, os.W_OK | os.X_OK) else None


def digest(*parts: str | bytes) -> str:
    """A name for an entry: the SHA-256 of ``parts`` (each length-prefixed, so no two lists collide), 32 hex digits."""
    h = hashlib.sha256()
    for p in parts:
        b = p.encode() if isinstance(p, str) else p
        h.update(len(b).to_bytes(8, "little"))
        h.update(b)
    return h.hexdigest()[:32]


@contextlib.contextmanager
def locked(where: Path) -> Iterator[None]:
    """Hold the folder's lock (an ``flock``; released when the process dies): one process at a time makes
    or prunes entries there, so two never write one entry at once."""
    fd = os.open(where / ".lock", os.O_RDWR | os.O_CREAT, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing releases the lock


def read(path: Path) -> bytes | None:
    """The bytes of entry ``path``, or None when it is missing, unreadable or too large. (It is not touched:
    numba's cache of a kernel module is keyed on the module file's modification time.)"""
    try:
        if path.stat().st_size > MAX_ENTRY_BYTES:
            return None
        return path.read_bytes()
    except OSError:
        return None


def write(path: Path, data: bytes) -> bool:
    """Write entry ``path`` whole or not at all (a temporary file beside it, renamed into place)."""
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
        try:
            with os.fdopen(fd, "wb") as out:
                out.write(data)
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
    except OSError:
        return False
    return True


def prune(where: Path, pattern: str, keep: int = KEEP) -> None:
    """Remove the oldest entries matching ``pattern`` beyond the newest ``keep``, with the files numba keeps
    for each in ``__pycache__`` (named after the entry)."""
    try:
        entries = sorted(where.glob(pattern), key=lambda p: p.stat().st_mtime, reverse=True)
    except OSError:
        return
    for old in entries[keep:]:
        with contextlib.suppress(OSError):
            old.unlink()
        for extra in (where / "__pycache__").glob(f"{old.stem}.*"):
            with contextlib.suppress(OSError):
                extra.unlink()
