"""A small PNG writer for heatmaps, so that the core can export pictures without Qt."""

from __future__ import annotations

import struct
import zlib

import numpy as np

# Colour ramp for heatmaps, from low to high: dark blue, teal, green, yellow.
RAMP = np.array(
    [
        [0.0, 20, 24, 82],
        [0.3, 33, 102, 145],
        [0.6, 42, 170, 130],
        [0.85, 180, 215, 70],
        [1.0, 250, 240, 40],
    ]
)


def colourise(values: np.ndarray, vmax: float | None = None) -> np.ndarray:
    """RGB uint8 image (same shape + 3) of ``values`` scaled to [0, vmax]."""
    v = np.asarray(values, dtype=np.float64)
    top = float(np.nanmax(v)) if vmax is None else float(vmax)
    t = np.clip(v / top, 0.0, 1.0) if top > 0 else np.zeros_like(v)
    out = np.empty(v.shape + (3,), dtype=np.uint8)
    for c in range(3):
        out[..., c] = np.interp(t, RAMP[:, 0], RAMP[:, c + 1]).round().astype(np.uint8)
    return out


def encode_png(rgb: np.ndarray) -> bytes:
    """PNG bytes of an (h, w, 3) uint8 image."""
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[r].tobytes() for r in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data))
            + tag
            + data
            + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
        )

    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(raw, 6))
        + chunk(b"IEND", b"")
    )
