"""A minimal PNG writer (stdlib ``zlib``): the viewer's screenshots need no imaging library."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from snakeik.model.files import atomic_write

__all__ = ["png_bytes", "write_png"]


def _chunk(tag: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)


def png_bytes(image: ArrayLike) -> bytes:
    """PNG file content of an ``(H, W, 3)`` RGB or ``(H, W, 4)`` RGBA uint8 image.

    Raises
    ------
    ValueError
        For another shape.
    """
    img = np.ascontiguousarray(np.asarray(image), dtype=np.uint8)
    if img.ndim != 3 or img.shape[2] not in (3, 4) or img.shape[0] < 1 or img.shape[1] < 1:
        raise ValueError(f"image must have shape (H, W, 3) or (H, W, 4), got {img.shape}")
    h, w, c = img.shape
    raw = b"".join(b"\x00" + img[y].tobytes() for y in range(h))  # filter type 0 on every row
    header = struct.pack(">IIBBBBB", w, h, 8, 6 if c == 4 else 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + _chunk(b"IHDR", header)
        + _chunk(b"IDAT", zlib.compress(raw, 6))
        + _chunk(b"IEND", b"")
    )


def write_png(path: str | Path, image: ArrayLike) -> Path:
    """Write ``image`` as a PNG file, atomically."""
    p = Path(path)
    atomic_write(p, png_bytes(image))
    return p
