"""examples/python/dataset.py: three small views of the bunny, their files, and cameras
that put each depth pixel back on the bunny."""

import json
import struct
import subprocess
import sys
import zlib

import numpy as np

from conftest import REPO, read_png_rgba8

W, H, VIEWS = 64, 48, 3


def read_png_grey(path):
    """An 8- or 16-bit grey PNG of unfiltered rows (what dataset.py writes)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height, bits, colour = struct.unpack(">IIBB", data[16:26])
    assert colour == 0
    pos, idat = 8, b""
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        if data[pos + 4 : pos + 8] == b"IDAT":
            idat += data[pos + 8 : pos + 8 + length]
        pos += 12 + length
    rows = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(height, -1)
    assert np.all(rows[:, 0] == 0), "unfiltered rows"
    return rows[:, 1:].copy() if bits == 8 else rows[:, 1:].copy().view(">u2").astype(np.uint16)


def bunny_bounds():
    obj = (REPO / "assets" / "models" / "bunny.obj").read_text().splitlines()
    v = np.array([line.split()[1:4] for line in obj if line.startswith("v ")], float)
    return v.min(axis=0), v.max(axis=0)


def test_the_dataset_example_writes_its_views(tmp_path):
    script = REPO / "examples" / "python" / "dataset.py"
    subprocess.run([sys.executable, str(script), "--views", str(VIEWS), "--width", str(W),
                    "--height", str(H), "--threads", "2", "--out", str(tmp_path)],
                   check=True, capture_output=True)
    cameras = json.loads((tmp_path / "cameras.json").read_text())
    assert (cameras["width"], cameras["height"]) == (W, H)
    assert len(cameras["views"]) == VIEWS
    k = cameras["intrinsics"]
    lo, hi = bunny_bounds()
    slack = 0.01 * np.linalg.norm(hi - lo)
    for i, view in enumerate(cameras["views"]):
        colour = read_png_rgba8(tmp_path / f"color_{i:04d}.png")
        depth = np.load(tmp_path / f"depth_{i:04d}.npy")
        mask = read_png_grey(tmp_path / f"mask_{i:04d}.png")
        assert colour.shape == (H, W, 4) and depth.shape == mask.shape == (H, W)
        assert depth.dtype == np.float32 and mask.dtype == np.uint8
        assert np.array_equal(np.isfinite(depth), mask != 0)
        assert set(np.unique(mask)) == {0, 1} and (mask != 0).sum() > W * H / 10
        assert np.all(depth[mask == 0] == np.inf)
        # Each covered pixel centre, at its depth, put back into the world through the
        # intrinsics and the OpenCV matrix, lies in the bunny's bounding box.
        v, u = np.nonzero(mask)
        z = depth[v, u].astype(float)
        camera = np.stack([(u + 0.5 - k["cx"]) / k["fx"] * z, (v + 0.5 - k["cy"]) / k["fy"] * z,
                           z, np.ones_like(z)])
        world = (np.linalg.inv(np.array(view["world_to_camera_opencv"])) @ camera)[:3].T
        assert np.all(world >= lo - slack) and np.all(world <= hi + slack), i
        gl = np.array(view["world_to_camera"]) @ np.array([*view["eye"], 1.0])
        assert np.allclose(gl[:3], 0, atol=1e-9)
