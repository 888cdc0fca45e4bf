"""machband against pyrender: the same orbit of views of the bunny, timed view by view.

Takes the bunny (assets/models/bunny.obj, loaded with trimesh) and renders N views on an
orbit around it (default 200, 640 x 480), one directional light and a grey diffuse
material in both, alternately through machband's prepared scene (set_camera per view)
and through pyrender's OffscreenRenderer (OSMesa, Mesa's software OpenGL: both on the
CPU). Prints seconds per view of each, their ratio, machband's Python overhead (the wall
time of a view against the library's own frame time, Renderer.stage_times), and writes
one view of each as PNG and their difference (mean absolute difference per channel).

What each returns: pyrender colour and depth (it always computes both); machband colour
and depth in one render (DEPTH below; False: colour only). Prints too how the depth maps
of one view differ (over the pixels both cover) and how many pixels only one covers.
The pictures are alike, not equal: pyrender shades with its metallic-roughness model,
machband with the fixed-function equation of docs/scene-format.md.

Not part of CI. Set-up (Debian; the pin of PyOpenGL 3.1.0 by pyrender fails under
OSMesa, 3.1.7 works):

    apt-get install -y libosmesa6
    python3 -m venv /work/venv-pyrender
    /work/venv-pyrender/bin/pip install ./python pyrender trimesh numpy
    /work/venv-pyrender/bin/pip install PyOpenGL==3.1.7
    PYOPENGL_PLATFORM=osmesa /work/venv-pyrender/bin/python examples/python/vs_pyrender.py

Options: --views N, --width W, --height H, --threads T (machband's; 0: one per core),
--out DIR (PNGs, default target/vs_pyrender).
"""

import argparse
import math
import os
import time
import zlib
import struct
from pathlib import Path

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import numpy as np
import pyrender
import trimesh

import machband

REPO = Path(__file__).resolve().parents[2]
# machband's depth AOV beside the colour, as pyrender gives both: render(..., depth=True)
# returns {"color": ..., "depth": ...} of one render.
DEPTH = True

LIGHT_TOWARDS = np.array([0.4, 0.8, 0.6]) / np.linalg.norm([0.4, 0.8, 0.6])
GREY = 0.8
FOV_DEG = 45.0


def orbit(centre, distance, views):
    """The eyes of `views` views around `centre`: one turn about +y, 20 degrees up."""
    up = math.radians(20.0)
    for k in range(views):
        a = 2.0 * math.pi * k / views
        offset = np.array([math.sin(a) * math.cos(up), math.sin(up), math.cos(a) * math.cos(up)])
        yield centre + distance * offset


def look_at(eye, target, up=(0.0, 1.0, 0.0)):
    """The camera-to-world pose of a camera at `eye` looking at `target` (OpenGL: the
    camera looks down its -z)."""
    back = eye - target
    back = back / np.linalg.norm(back)
    right = np.cross(up, back)
    right = right / np.linalg.norm(right)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = right, np.cross(back, right), back, eye
    return pose


def machband_side(mesh, width, height, threads, near, far):
    """machband's renderer and prepared scene of `mesh`: one white directional light, a
    grey diffuse material (OpenGL's default ambient), Phong shading, sRGB."""
    scene = machband.Scene.from_trimesh(
        mesh,
        width=width,
        height=height,
        camera={"fov": FOV_DEG, "near": near, "far": far},
        lights=[{"position": [*LIGHT_TOWARDS, 0.0], "specular": [0.0] * 3}],
        material={"diffuse": [GREY] * 3},
    )
    renderer = machband.Renderer(threads=threads)
    return renderer, renderer.prepare(scene)


def pyrender_side(mesh, width, height, near, far):
    """pyrender's renderer, scene and camera node: the same light (intensity 1, pointing
    along -LIGHT_TOWARDS), a grey non-metallic rough material, ambient 0.2 x 0.2 as
    machband's global ambient times the default material's."""
    material = pyrender.MetallicRoughnessMaterial(
        baseColorFactor=[GREY, GREY, GREY, 1.0], metallicFactor=0.0, roughnessFactor=1.0)
    scene = pyrender.Scene(ambient_light=[0.04, 0.04, 0.04], bg_color=[0.0, 0.0, 0.0, 1.0])
    scene.add(pyrender.Mesh.from_trimesh(mesh, material=material, smooth=True))
    light_pose = look_at(LIGHT_TOWARDS, np.zeros(3))
    scene.add(pyrender.DirectionalLight(color=np.ones(3), intensity=math.pi), pose=light_pose)
    camera = pyrender.PerspectiveCamera(yfov=math.radians(FOV_DEG), aspectRatio=width / height,
                                        znear=near, zfar=far)
    node = scene.add(camera, pose=np.eye(4))
    return pyrender.OffscreenRenderer(width, height), scene, node


def machband_view(renderer, prepared):
    """A render of the prepared scene's view: its colour, and its depth where DEPTH
    (else None)."""
    if DEPTH:
        out = renderer.render(prepared, depth=True)
        return out["color"], out["depth"]
    return renderer.render(prepared), None


def compare_depth(view, ours, theirs):
    """Prints how machband's depth (inf where no mesh) and pyrender's (0 there) of one
    view differ: over the pixels both cover, and the pixels only one covers."""
    m_cover, p_cover = np.isfinite(ours), theirs > 0
    both = m_cover & p_cover
    diff = np.abs(ours[both].astype(np.float64) - theirs[both])
    print(f"view {view} depth: {both.sum()} pixels both cover, mean absolute difference "
          f"{diff.mean():.3g}, max {diff.max():.3g} (depth {theirs[both].min():.3g} to "
          f"{theirs[both].max():.3g}); covered by one only: {(m_cover != p_cover).sum()} "
          f"(machband only {(m_cover & ~p_cover).sum()}, pyrender only "
          f"{(p_cover & ~m_cover).sum()})")


def write_png(path, rgb):
    """An (H, W, 3) uint8 array as an 8-bit RGB PNG."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(h))

    def chunk(kind, body):
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    Path(path).write_bytes(b"\x89PNG\r\n\x1a\n"
                           + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                           + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--views", type=int, default=200)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--threads", type=int, default=0)
    parser.add_argument("--out", type=Path, default=REPO / "target" / "vs_pyrender")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    mesh = trimesh.load(REPO / "assets" / "models" / "bunny.obj", process=False)
    lo, hi = mesh.bounds
    centre, radius = (lo + hi) / 2.0, np.linalg.norm(hi - lo) / 2.0
    distance = radius / math.sin(math.radians(FOV_DEG) / 2.0)
    near, far = 0.5 * (distance - radius), 2.0 * (distance + radius)
    renderer, prepared = machband_side(mesh, args.width, args.height, args.threads, near, far)
    offscreen, pscene, camera_node = pyrender_side(mesh, args.width, args.height, near, far)

    eyes = list(orbit(centre, distance, args.views))
    # One warm-up view each (first-frame allocations, shader compilation).
    prepared.set_camera(eye=eyes[0], target=centre)
    machband_view(renderer, prepared)
    pscene.set_pose(camera_node, look_at(eyes[0], centre))
    offscreen.render(pscene)

    mb_wall = pr_wall = mb_frame = 0.0
    keep = args.views // 8
    for k, eye in enumerate(eyes):
        t0 = time.perf_counter()
        prepared.set_camera(eye=eye, target=centre)
        colour, depth = machband_view(renderer, prepared)
        t1 = time.perf_counter()
        pscene.set_pose(camera_node, look_at(eye, centre))
        p_colour, p_depth = offscreen.render(pscene)
        t2 = time.perf_counter()
        mb_wall += t1 - t0
        pr_wall += t2 - t1
        mb_frame += renderer.stage_times["frame"]
        if k == keep:
            kept = (colour[..., :3].copy(), p_colour.copy(), depth, p_depth.copy())
    offscreen.delete()
    # machband again alone, the same views: what the interleaving with pyrender (its
    # llvmpipe threads on the same cores, the caches) costs it.
    alone = alone_frame = 0.0
    for eye in eyes:
        t0 = time.perf_counter()
        prepared.set_camera(eye=eye, target=centre)
        machband_view(renderer, prepared)
        alone += time.perf_counter() - t0
        alone_frame += renderer.stage_times["frame"]

    n = args.views
    mb, pr, lib = mb_wall / n, pr_wall / n, mb_frame / n
    print(f"{n} views of the bunny ({len(mesh.faces)} triangles), {args.width} x {args.height}, "
          f"one directional light; machband on {renderer.threads} threads, pyrender on OSMesa")
    print(f"machband (colour{' and depth' if DEPTH else ' only'}):                "
          f"{mb * 1e3:8.3f} ms per view")
    print(f"pyrender (colour and depth):               {pr * 1e3:8.3f} ms per view")
    print(f"ratio pyrender / machband: {pr / mb:.2f}")
    print(f"machband's library frame time (Renderer.stage_times) {lib * 1e3:.3f} ms per view; "
          f"outside it (Python: set_camera, the call, the new array; the frame's own "
          f"set-up outside the stage timers) {(mb - lib) * 1e3:.3f} ms "
          f"({(mb - lib) / mb * 100:.1f} % of the view)")
    alone, alone_frame = alone / n, alone_frame / n
    print(f"machband alone (the same views, no pyrender between): {alone * 1e3:.3f} ms per "
          f"view, library frame time {alone_frame * 1e3:.3f} ms, outside it "
          f"{(alone - alone_frame) * 1e3:.3f} ms")
    m, p, m_depth, p_depth = kept
    if m_depth is not None:
        compare_depth(keep, m_depth, p_depth)
    diff = np.abs(m.astype(np.int16) - p.astype(np.int16))
    print(f"view {keep}: mean absolute difference {diff.mean():.2f} of 255 per channel "
          f"(max {diff.max()}); images in {args.out}")
    write_png(args.out / "machband.png", m)
    write_png(args.out / "pyrender.png", p)
    # The difference, 4x amplified, as an image.
    write_png(args.out / "difference.png", np.clip(diff * 4, 0, 255).astype(np.uint8))


if __name__ == "__main__":
    main()
