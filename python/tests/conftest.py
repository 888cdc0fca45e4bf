"""Shared fixtures: the machband command line (the oracle of the image tests) and a
minimal PNG reader for the 8-bit RGBA files it writes."""

import os
import struct
import subprocess
import zlib
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


def read_png_rgba8(path):
    """The pixels of an 8-bit RGBA, non-interlaced PNG (what `machband render` writes) as
    an (H, W, 4) uint8 array."""
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, header = 8, [], None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    width, height, depth, colour, _, _, interlace = header
    assert (depth, colour, interlace) == (8, 6, 0), "only 8-bit RGBA, not interlaced"
    raw = zlib.decompress(b"".join(idat))
    bpp, row = 4, width * 4
    out = np.zeros((height, row), dtype=np.uint8)
    prev = np.zeros(row, dtype=np.int32)
    for y in range(height):
        start = y * (row + 1)
        kind = raw[start]
        line = np.frombuffer(raw, dtype=np.uint8, count=row, offset=start + 1).astype(np.int32)
        cur = np.zeros(row, dtype=np.int32)
        if kind == 0:
            cur = line
        elif kind == 2:
            cur = (line + prev) & 0xFF
        else:  # 1 (sub), 3 (average), 4 (Paeth): left-dependent, byte by byte
            for i in range(row):
                left = cur[i - bpp] if i >= bpp else 0
                up = prev[i]
                if kind == 1:
                    pred = left
                elif kind == 3:
                    pred = (left + up) >> 1
                elif kind == 4:
                    upleft = prev[i - bpp] if i >= bpp else 0
                    p = left + up - upleft
                    pa, pb, pc = abs(p - left), abs(p - up), abs(p - upleft)
                    pred = left if pa <= pb and pa <= pc else (up if pb <= pc else upleft)
                else:
                    raise AssertionError(f"unknown PNG filter {kind}")
                cur[i] = (line[i] + pred) & 0xFF
        out[y] = cur
        prev = cur
    return out.reshape(height, width, 4)


@pytest.fixture(scope="session")
def cli():
    """The machband command line: $MACHBAND_CLI, else target/release/machband."""
    path = Path(os.environ.get("MACHBAND_CLI", REPO / "target" / "release" / "machband"))
    if not path.exists():
        pytest.fail(f"{path} not found: cargo build --release (or set MACHBAND_CLI)")
    return path


@pytest.fixture
def cli_render(cli, tmp_path):
    """Renders with the command line into a PNG and returns its pixels."""

    def render(*args):
        out = tmp_path / "cli.png"
        subprocess.run([str(cli), "render", *map(str, args), "-o", str(out)], check=True,
                       capture_output=True)
        return read_png_rgba8(out)

    return render
