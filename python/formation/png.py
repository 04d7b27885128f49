"""Writing an 8-bit RGB PNG with the standard library only: bitmap worlds, test maps, plain images.

    from formation.png import write_png
    write_png("box.png", [[(255, 255, 255)] * 40 for _ in range(20)])   # 40 x 20, all free

This module imports nothing from the package (nor the native module), so a script of the
repository can load it by path on a clone where the package is not built
(worlds/make_worlds.py does). The bytes are a function of the pixels alone: the same pixels
give the same file, which is how the bundled worlds stay byte-identical when regenerated.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Sequence

__all__ = ["write_png"]


def _chunk(kind: bytes, data: bytes) -> bytes:
    body = kind + data
    return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)


def write_png(path: str | os.PathLike[str], pixels: Sequence[Sequence[Sequence[int]]]) -> None:
    """Writes `pixels`, rows of (r, g, b) triples of 0-255 (row 0 at the top), to `path` as
    an 8-bit RGB, non-interlaced PNG: no filter, one IDAT chunk, zlib level 9.

    Raises ``ValueError`` when there are no pixels, the rows are not all the same width, a
    pixel has not three channels, or a channel is outside 0-255.
    """
    h = len(pixels)
    w = len(pixels[0]) if h else 0
    if w == 0:
        raise ValueError("write_png: no pixels")
    raw = bytearray()
    for y, row in enumerate(pixels):
        if len(row) != w:
            raise ValueError(f"write_png: row {y} is {len(row)} pixels wide, row 0 {w}")
        if any(len(px) != 3 for px in row):
            raise ValueError(f"write_png: row {y} has a pixel without exactly three channels (r, g, b)")
        raw.append(0)  # filter type 0 (none)
        try:
            raw.extend(c for px in row for c in px)
        except ValueError as e:
            raise ValueError(f"write_png: row {y} has a channel outside 0-255") from e
    png = b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    png += _chunk(b"IDAT", zlib.compress(bytes(raw), 9)) + _chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)
