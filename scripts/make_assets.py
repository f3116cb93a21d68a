#!/usr/bin/env python3
"""Writes the generated assets the shipped scenes use, from nothing but the standard library:

- shaders/models/uv_sphere.obj: a UV sphere with texture coordinates (`vt`: u the longitude,
  v the latitude, both in [0, 1], the seam's vertices doubled) and normals (`vn`); no shipped
  model had `vt`.
- shaders/scenes/test_pattern64.png: the renderer's default 64x64 test texture (the one a
  texture parameter gets without an image) as a PNG, so that a scene, which names every
  image, can bind it.

Rerun from the repository's root: `python3 scripts/make_assets.py`. The output is
deterministic; tests/tests/scene_files.rs checks both files against what they stand for.
"""

import math
import struct
import zlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SEGMENTS = 24  # around the axis
RINGS = 12  # pole to pole


def uv_sphere() -> str:
    lines = [
        "# A UV sphere of radius 1 with texture coordinates, written by scripts/make_assets.py:",
        f"# {SEGMENTS} segments around y, {RINGS} rings from pole to pole; u = longitude,",
        "# v = latitude (0 at the south pole), the seam's column doubled so that u runs 0 to 1.",
    ]
    for r in range(RINGS + 1):
        theta = math.pi * r / RINGS  # from the south pole
        for s in range(SEGMENTS + 1):
            phi = 2.0 * math.pi * s / SEGMENTS
            x = math.sin(theta) * math.cos(phi)
            y = -math.cos(theta)
            z = -math.sin(theta) * math.sin(phi)
            lines.append(f"v {x:.6f} {y:.6f} {z:.6f}")
            lines.append(f"vt {s / SEGMENTS:.6f} {r / RINGS:.6f}")
            lines.append(f"vn {x:.6f} {y:.6f} {z:.6f}")
    row = SEGMENTS + 1
    for r in range(RINGS):
        for s in range(SEGMENTS):
            a = r * row + s + 1  # OBJ indices start at 1
            b, c, d = a + 1, a + row + 1, a + row
            # Counter-clockwise seen from outside; the poles' degenerate halves left out.
            if r > 0:
                lines.append(f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}")
            if r < RINGS - 1:
                lines.append(f"f {a}/{a}/{a} {c}/{c}/{c} {d}/{d}/{d}")
    return "\n".join(lines) + "\n"


def test_pattern(w: int = 64, h: int = 64) -> bytes:
    """MipTexture::test_pattern(64, 64): a checker of 8x8 squares over red and green ramps."""
    cw, ch = max(w // 8, 1), max(h // 8, 1)
    raw = bytearray()
    for y in range(h):
        raw.append(0)  # filter: none
        for x in range(w):
            light = (x // cw + y // ch) % 2 == 0
            raw += bytes([x * 255 // (w - 1), y * 255 // (h - 1), 224 if light else 32])

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)  # 8-bit RGB
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(bytes(raw), 9))
        + chunk(b"IEND", b"")
    )


if __name__ == "__main__":
    (ROOT / "shaders/models/uv_sphere.obj").write_text(uv_sphere())
    (ROOT / "shaders/scenes/test_pattern64.png").write_bytes(test_pattern())
