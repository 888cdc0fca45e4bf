"""Seconds per view of a prepared scene rendered from Python: VIEWS views of a scene on
a circle around its camera's target, each a set_camera and a render into a new uint8
array (and again into one `out` array; then the scene's own view VIEWS times, what
`machband bench` renders), against the library's own frame time of the
same scene file at the same size (`machband bench --json`, run here on a copy of the
file with the width and height replaced and its OBJ paths made absolute). Usage:

    python python/bench.py SCENE.toml [--views 200] [--width 640] [--height 480]
        [--shading phong] [--threads 0] [--cli target/release/machband]
"""

import argparse
import json
import math
import re
import tempfile
from pathlib import Path
import statistics
import subprocess
import time

import numpy as np

import machband


def orbit(camera, k, views):
    """The eye of view k of `views`: the scene camera's eye turned about the vertical
    axis through its target."""
    (ex, ey, ez), (tx, _, tz) = camera["eye"], camera["target"]
    a = 2.0 * math.pi * k / views
    dx, dz = ex - tx, ez - tz
    return (tx + dx * math.cos(a) - dz * math.sin(a), ey, tz + dx * math.sin(a) + dz * math.cos(a))


def timed(renderer, prepared, views, out=None, move=True):
    """Seconds of each of `views` views: set_camera (where `move`) and render."""
    camera = prepared.camera
    times = []
    for k in range(views):
        start = time.perf_counter()
        if move:
            prepared.set_camera(eye=orbit(camera, k, views))
        renderer.render(prepared, out=out)
        times.append(time.perf_counter() - start)
    prepared.set_camera(eye=camera["eye"])
    return times


def sized_copy(path, width, height, folder):
    """A copy of the scene file at `path` in `folder`, `width` x `height`, its mesh paths
    absolute."""
    path = Path(path).resolve()
    text = path.read_text()
    text = re.sub(r"(?m)^width\s*=.*$", f"width = {width}", text, count=1)
    text = re.sub(r"(?m)^height\s*=.*$", f"height = {height}", text, count=1)
    text = re.sub(r'(?m)^(obj|gltf)\s*=\s*"([^"]+)"',
                  lambda m: f'{m[1]} = "{(path.parent / m[2]).as_posix()}"', text)
    copy = Path(folder) / path.name
    copy.write_text(text)
    return copy


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("--views", type=int, default=200)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--shading", default="phong")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--cli", default="target/release/machband")
    args = ap.parse_args()

    folder = tempfile.mkdtemp()
    path = sized_copy(args.scene, args.width, args.height, folder)
    scene = machband.Scene.load(path)
    assert (scene.width, scene.height) == (args.width, args.height)
    scene.shading = args.shading
    renderer = machband.Renderer(args.threads)
    prepared = renderer.prepare(scene)
    timed(renderer, prepared, 20)  # warm-up: threads, buffers, caches
    out = np.empty((args.height, args.width, 4), np.uint8)
    print(f"{args.scene} at {args.width}x{args.height}, {args.shading}, {scene.triangles} "
          f"triangles, {renderer.threads} threads, {args.views} views")
    medians = {}
    runs = (("orbit, new array", None, True), ("orbit, out=", out, True),
            ("one view, out=", out, False))
    for name, o, move in runs:
        t = timed(renderer, prepared, args.views, o, move)
        medians[name] = 1e3 * statistics.median(t)
        print(f"python, {name:16}: {sum(t):.3f} s, mean {1e3 * statistics.mean(t):.3f} ms, "
              f"median {medians[name]:.3f} ms per view")
    bench = [args.cli, "bench", "--json", "--shading", args.shading, "--threads",
             str(args.threads), "--frames", str(args.views), str(path)]
    line = subprocess.run(bench, check=True, capture_output=True, text=True).stdout
    lib = json.loads(line.strip().splitlines()[-1])["median_ms"]
    print(f"library (machband bench --json, {args.views} frames of one view): median {lib:.3f} ms")
    for name, m in medians.items():
        print(f"python overhead, {name:16}: {m - lib:+.3f} ms per view ({m / lib:.2f}x)")


if __name__ == "__main__":
    main()
