"""A data set of views of a mesh: colour, depth and a mask per view, and the cameras.

Takes a scene file (default assets/models/bunny.obj; any glTF, OBJ or TOML scene that
`machband.Scene.load` reads) and renders N views (default 200, 640 x 480) on an orbit
around its camera's target (one turn about +y, 20 degrees up, at the distance of the
scene's camera from its target, with its field of view) through one prepared scene,
colour, depth and mesh ids in one render a view. Writes into OUT (default
target/dataset):

- color_0007.png: 8-bit RGBA in the scene's encoding;
- depth_0007.npy: (H, W) float32, the distance along the view axis, inf where no mesh;
- mask_0007.png: grey, each pixel's mesh index + 1, 0 where no mesh (8-bit; 16-bit
  with --mask-bits 16, for scenes of 255 meshes or more);
- cameras.json: the image size, the intrinsics (fx, fy, cx, cy in pixels, (0, 0) the
  top-left corner of the top-left pixel) and per view its eye, target, up, fov (vertical,
  degrees) and 4x4 world-to-camera matrices, row-major: `world_to_camera` in OpenGL's
  axes (x right, y up, the camera looking down -z: depth = -z) and
  `world_to_camera_opencv` in OpenCV's (x right, y down, z forward: depth = z, and
  u = fx * x / z + cx, v = fy * y / z + cy).

Needs only numpy (the PNGs are written here with zlib). Usage:

    python examples/python/dataset.py [SCENE] [--views N] [--width W] [--height H]
        [--out DIR] [--threads T] [--mask-bits 8|16]
"""

import argparse
import json
import math
import struct
import time
import zlib
from pathlib import Path

import numpy as np

import machband

REPO = Path(__file__).resolve().parents[2]
ELEVATION_DEG = 20.0


def write_png(path, pixels):
    """An (H, W, 4) uint8 array as 8-bit RGBA, an (H, W) uint8 or uint16 array as 8- or
    16-bit grey: one IDAT, no filtering."""
    h, w = pixels.shape[:2]
    colour = 6 if pixels.ndim == 3 else 0
    bits = 16 if pixels.dtype == np.uint16 else 8
    rows = pixels.astype(">u2") if bits == 16 else pixels
    raw = b"".join(b"\x00" + rows[y].tobytes() for y in range(h))

    def chunk(kind, body):
        crc = zlib.crc32(kind + body) & 0xFFFFFFFF
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", crc)

    header = struct.pack(">IIBBBBB", w, h, bits, colour, 0, 0, 0)
    Path(path).write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
                           + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def orbit(target, distance, views):
    """The eyes of `views` views around `target`: one turn about +y, ELEVATION_DEG up."""
    up = math.radians(ELEVATION_DEG)
    for k in range(views):
        a = 2.0 * math.pi * k / views
        offset = np.array([math.sin(a) * math.cos(up), math.sin(up), math.cos(a) * math.cos(up)])
        yield target + distance * offset


def world_to_camera(eye, target, up):
    """The 4x4 world-to-camera matrix of a camera at `eye` looking at `target` (OpenGL's
    axes: x right, y up, looking down -z)."""
    back = (eye - target) / np.linalg.norm(eye - target)
    right = np.cross(up, back)
    right /= np.linalg.norm(right)
    rotation = np.stack([right, np.cross(back, right), back])
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = rotation, -rotation @ eye
    return m


# OpenGL's camera axes to OpenCV's: y and z turned round.
GL_TO_CV = np.diag([1.0, -1.0, -1.0, 1.0])


def intrinsics(width, height, fov_deg):
    """fx, fy, cx, cy in pixels of a perspective camera of vertical field of view
    `fov_deg` and square pixels."""
    fy = height / 2.0 / math.tan(math.radians(fov_deg) / 2.0)
    return {"fx": fy, "fy": fy, "cx": width / 2.0, "cy": height / 2.0}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scene", nargs="?", type=Path,
                        default=REPO / "assets" / "models" / "bunny.obj")
    parser.add_argument("--views", type=int, default=200)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--threads", type=int, default=0)
    parser.add_argument("--mask-bits", type=int, choices=(8, 16), default=8)
    parser.add_argument("--out", type=Path, default=REPO / "target" / "dataset")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    scene = machband.Scene.load(args.scene)
    scene.width, scene.height = args.width, args.height
    camera = scene.camera
    if camera["fov"] is None:
        parser.error(f"{args.scene}: an orthographic camera; this data set is perspective")
    target, up, fov = np.array(camera["target"]), np.array(camera["up"]), camera["fov"]
    distance = float(np.linalg.norm(np.array(camera["eye"]) - target))
    renderer = machband.Renderer(threads=args.threads)
    prepared = renderer.prepare(scene)
    colour = np.empty((args.height, args.width, 4), np.uint8)
    mask_type, mask_max = (np.uint8, 255) if args.mask_bits == 8 else (np.uint16, 65535)

    views = []
    start = time.perf_counter()
    for k, eye in enumerate(orbit(target, distance, args.views)):
        prepared.set_camera(eye=eye, target=target, up=up)
        out = renderer.render(prepared, out=colour, depth=True, ids=True)
        mesh = out["mesh"]
        if mesh.max() >= mask_max:
            parser.error(f"mesh {mesh.max()} does not fit a {args.mask_bits}-bit mask: "
                         "--mask-bits 16")
        write_png(args.out / f"color_{k:04d}.png", colour)
        np.save(args.out / f"depth_{k:04d}.npy", out["depth"])
        write_png(args.out / f"mask_{k:04d}.png", (mesh + 1).astype(mask_type))
        gl = world_to_camera(eye, target, up)
        views.append({
            "color": f"color_{k:04d}.png", "depth": f"depth_{k:04d}.npy",
            "mask": f"mask_{k:04d}.png",
            "eye": eye.tolist(), "target": target.tolist(), "up": up.tolist(), "fov": fov,
            "world_to_camera": gl.tolist(), "world_to_camera_opencv": (GL_TO_CV @ gl).tolist(),
        })
    seconds = time.perf_counter() - start
    cameras = {
        "scene": str(args.scene), "width": args.width, "height": args.height,
        "intrinsics": intrinsics(args.width, args.height, fov),
        "depth": "distance along the view axis (OpenCV z, OpenGL -z); inf where no mesh",
        "mask": "mesh index + 1, 0 where no mesh",
        "views": views,
    }
    (args.out / "cameras.json").write_text(json.dumps(cameras, indent=1))
    print(f"{args.views} views of {args.scene.name} at {args.width} x {args.height} in "
          f"{args.out}: {seconds / args.views * 1e3:.2f} ms a view (render and files)")


if __name__ == "__main__":
    main()
