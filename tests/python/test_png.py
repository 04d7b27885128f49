"""`formation.png.write_png`: the one PNG writer of the Python tools and tests."""

from __future__ import annotations

import struct
import subprocess
import sys
import zlib
from pathlib import Path

import pytest

from formation.png import write_png

from conftest import REPO, WORLDS


def read_rgb_png(data: bytes) -> list[list[tuple[int, int, int]]]:
    """Decodes what `write_png` writes (8-bit RGB, filter 0 on every row), checking every
    chunk's CRC; asserts on anything else."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, chunks = 8, []
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        body = data[pos + 4 : pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length : pos + 12 + length])
        assert zlib.crc32(body) & 0xFFFFFFFF == crc, body[:4]
        chunks.append((body[:4], body[4:]))
        pos += 12 + length
    assert [k for k, _ in chunks] == [b"IHDR", b"IDAT", b"IEND"]
    w, h, depth, colour, *_ = struct.unpack(">IIBBBBB", chunks[0][1])
    assert (depth, colour) == (8, 2)
    raw = zlib.decompress(chunks[1][1])
    stride = 1 + 3 * w
    assert len(raw) == h * stride
    rows = [raw[y * stride : (y + 1) * stride] for y in range(h)]
    assert rows and all(r[0] == 0 for r in rows)
    return [[(r[1 + 3 * x], r[2 + 3 * x], r[3 + 3 * x]) for x in range(w)] for r in rows]


def test_round_trip(tmp_path: Path) -> None:
    pixels = [[(x * 40, y * 60, (x + y) % 256) for x in range(5)] for y in range(3)]
    write_png(tmp_path / "a.png", pixels)
    assert read_rgb_png((tmp_path / "a.png").read_bytes()) == pixels
    # Lists and str paths do as well as tuples and Paths.
    write_png(str(tmp_path / "b.png"), [[list(px) for px in row] for row in pixels])
    assert (tmp_path / "b.png").read_bytes() == (tmp_path / "a.png").read_bytes()


@pytest.mark.parametrize("name", ["thesis/test08.png", "traps/cup.png", "maps/fences.png"])
def test_rewrites_the_bundled_worlds_byte_for_byte(tmp_path: Path, name: str) -> None:
    """worlds/make_worlds.py writes with this function: the same pixels, the same file."""
    shipped = (WORLDS / name).read_bytes()
    write_png(tmp_path / "w.png", read_rgb_png(shipped))
    assert (tmp_path / "w.png").read_bytes() == shipped


@pytest.mark.parametrize(
    "pixels, message",
    [
        ([], "no pixels"),
        ([[]], "no pixels"),
        ([[(0, 0, 0)], [(0, 0, 0), (0, 0, 0)]], "row 1 is 2 pixels wide"),
        ([[(0, 0)]], "three channels"),
        ([[(0, 0, 256)]], "outside 0-255"),
    ],
)
def test_refuses_bad_pixels(tmp_path: Path, pixels: list, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        write_png(tmp_path / "bad.png", pixels)
    assert not (tmp_path / "bad.png").exists()


def test_make_worlds_loads_it_without_the_package(tmp_path: Path) -> None:
    """worlds/make_worlds.py runs on a fresh clone: it loads png.py by path, and importing
    it imports neither the package nor its native module."""
    script = (
        "import importlib.util, sys\n"
        f"spec = importlib.util.spec_from_file_location('make_worlds', {str(WORLDS / 'make_worlds.py')!r})\n"
        "mod = importlib.util.module_from_spec(spec)\n"
        "spec.loader.exec_module(mod)\n"
        "assert not [m for m in sys.modules if m.split('.')[0] == 'formation'], sorted(sys.modules)\n"
        f"mod.write_png({str(tmp_path / 'm.png')!r}, [[mod.RED, mod.WHITE]])\n"
    )
    run = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert read_rgb_png((tmp_path / "m.png").read_bytes()) == [[(255, 0, 0), (255, 255, 255)]]
