"""PNG files from RGB arrays (no imaging library needed): the pictures of grid pools in docs/."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

from lsys_studio.export.atomic import atomic_write

__all__ = ["png_bytes", "write_png"]


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def png_bytes(rgb: np.ndarray, scale: int = 1) -> bytes:
    """An 8-bit RGB PNG of ``rgb`` (``h x w x 3``, values 0..1), each pixel drawn ``scale`` x ``scale``."""
    img = np.clip(np.rint(np.asarray(rgb, dtype=float) * 255), 0, 255).astype(np.uint8)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError("png_bytes: expected an h x w x 3 array")
    img = img.repeat(scale, axis=0).repeat(scale, axis=1)
    h, w, _ = img.shape
    raw = b"".join(b"\x00" + img[y].tobytes() for y in range(h))
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + _chunk(b"IDAT", zlib.compress(raw, 9)) + _chunk(b"IEND", b""))


def write_png(path: str | Path, rgb: np.ndarray, scale: int = 1) -> None:
    """Write ``rgb`` as a PNG file (atomically: a reader never sees half a file)."""
    data = png_bytes(rgb, scale)
    with atomic_write(Path(path), "wb") as f:
        f.write(data)
