"""sRGB PNG encoding of linear images, for Jupyter (RenderResult._repr_png_).

Tone-mapped exactly like the CLI's PNG preview (src/image/image.h
linearToSrgb): each channel clamped to [0, 1], then the sRGB transfer
function (IEC 61966-2-1), then rounded to 8 bits. Pure Python + numpy + zlib,
so it needs no imaging library.
"""
from __future__ import annotations

import struct
import zlib
from typing import Any

import numpy as np


def linear_to_srgb8(rgb: Any) -> np.ndarray:
    """float (H, W, 3) linear -> uint8 (H, W, 3) sRGB, clamped to [0, 1] first."""
    v = np.clip(np.asarray(rgb, dtype=np.float32), 0.0, 1.0)
    s = np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(v, 1.0 / 2.4) - 0.055)
    # OIIO's float -> uint8 conversion rounds to nearest: do the same.
    return np.clip(np.floor(s * 255.0 + 0.5), 0, 255).astype(np.uint8)


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def encode_png(rgb8: np.ndarray) -> bytes:
    """uint8 (H, W, 3) -> PNG bytes (8-bit RGB, filter 0 on every row, sRGB chunk)."""
    a = np.ascontiguousarray(rgb8, dtype=np.uint8)
    if a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"expected an (H, W, 3) array, got shape {a.shape}")
    h, w = a.shape[:2]
    raw = b"".join(b"\x00" + a[y].tobytes() for y in range(h))
    ihdr = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr) + _chunk(b"sRGB", b"\x00")
            + _chunk(b"IDAT", zlib.compress(raw, 6)) + _chunk(b"IEND", b""))


def repr_png(result: Any) -> bytes:
    """RenderResult._repr_png_: the beauty as the CLI's --preview would show it."""
    return encode_png(linear_to_srgb8(result.beauty))
