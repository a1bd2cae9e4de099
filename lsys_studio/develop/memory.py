"""Process-wide allocator tuning for engines that make large arrays or strings over and over.

A block above glibc's mmap threshold (128 KiB by default) is mapped fresh on every allocation, page-faulted
in and unmapped on free: for a 128 x 128 state array or a D0L word of a few MB that costs more than the
arithmetic or the copy itself. :func:`keep_freed_memory` raises the mmap and trim thresholds once per process,
so such blocks are reused from the heap; only memory use after large frees changes (it is returned to the
system later).
"""

from __future__ import annotations

import ctypes
import sys

__all__ = ["keep_freed_memory"]

_TUNED = False


def keep_freed_memory() -> None:
    """Let glibc keep freed memory for reuse (once per process; a no-op elsewhere than glibc)."""
    global _TUNED
    if _TUNED or not sys.platform.startswith("linux"):
        return
    _TUNED = True
    try:
        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt(-3, 32 << 20)  # M_MMAP_THRESHOLD: 32 MiB
        libc.mallopt(-1, 128 << 20)  # M_TRIM_THRESHOLD: 128 MiB
    except (OSError, AttributeError):
        pass  # not glibc: nothing to tune
