"""AOVs from Python: render(..., depth=True, normals=True, ids=True) against hand-worked
values, the command line's EXR layers, the colour without them and another thread
count."""

import _thread
import math
import subprocess
import threading
import time

import numpy as np
import pytest

import machband
from conftest import REPO

W, H = 80, 60
FOV = 40.0
EYE = (0.0, 0.0, 5.0)


@pytest.fixture(scope="module")
def renderer():
    return machband.Renderer(threads=2)


def quad_scene(tilt_deg=0.0):
    """A 2x2 quad through the origin, turned `tilt_deg` about x, facing a perspective
    camera 5 units away on +z."""
    v = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float)
    a = math.radians(tilt_deg)
    rot = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    v = v @ rot.T
    f = np.array([[0, 1, 2], [0, 2, 3]])
    camera = {"eye": EYE, "target": (0, 0, 0), "up": (0, 1, 0), "fov": FOV,
              "near": 0.5, "far": 50.0}
    scene = machband.Scene.from_mesh(v, f, camera=camera, width=W, height=H)
    return scene, rot @ np.array([0.0, 0.0, 1.0])


def pixel_rays():
    """Each pixel centre's eye ray in camera space (x right, y up, z = -1 forward)."""
    t = math.tan(math.radians(FOV) / 2)
    x = ((np.arange(W) + 0.5) / W * 2 - 1) * t * W / H
    y = (1 - (np.arange(H) + 0.5) / H * 2) * t
    return np.meshgrid(x, y)


TWO_CUBES = """
format = 1
[output]
width = {w}
height = {h}
samples = {samples}
background = [0.1, 0.1, 0.1]
[camera]
eye = [0.0, 1.0, 6.0]
target = [0.0, 0.0, 0.0]
fovy_deg = 40.0
near = 0.5
far = 50.0
[[mesh]]
cube = {{ size = 1.5 }}
translate = [-1.3, 0.0, 0.0]
[[mesh]]
sphere = {{ radius = 0.8, segments = 16, rings = 8 }}
translate = [1.3, 0.0, 0.0]
"""


def two_mesh_file(tmp_path, samples=1):
    path = tmp_path / "two.toml"
    path.write_text(TWO_CUBES.format(w=W, h=H, samples=samples))
    return path


# --- hand-worked values -----------------------------------------------------------------


def test_depth_of_a_quad_facing_the_camera_is_its_distance(renderer):
    scene, _ = quad_scene()
    out = renderer.render(scene, depth=True, normals=True, ids=True)
    assert set(out) == {"color", "depth", "normal", "mesh", "triangle"}
    depth, normal = out["depth"], out["normal"]
    assert depth.dtype == np.float32 and depth.shape == (H, W)
    assert normal.dtype == np.float32 and normal.shape == (H, W, 3)
    covered = out["mesh"] == 0
    # The quad spans +-1 at 5 units: tan(20 deg) * 5 = 1.82 half height, so 55% of rows.
    rows = covered.any(axis=1).sum()
    assert abs(rows - H * 1 / (5 * math.tan(math.radians(FOV / 2)))) <= 2
    assert np.allclose(depth[covered], 5.0, rtol=1e-5)
    assert np.allclose(normal[covered], [0, 0, 1], atol=1e-5)


def test_depth_of_a_tilted_quad_is_the_eye_rays_distance(renderer):
    scene, n = quad_scene(tilt_deg=35.0)
    out = renderer.render(scene, depth=True, ids=True)
    assert "normal" not in out
    x, y = pixel_rays()
    # Camera space is world space moved by -eye (the camera looks down -z, up +y): the
    # plane n.p = 0 meets eye + t * (x, y, -1) at t = -n.eye / n.(x, y, -1), and t is
    # the distance along the view axis.
    t = -np.dot(n, EYE) / (n[0] * x + n[1] * y - n[2])
    covered = out["mesh"] == 0
    assert covered.sum() > W * H / 8
    assert np.allclose(out["depth"][covered], t[covered], rtol=1e-4)


def test_the_background_values(renderer):
    scene, _ = quad_scene()
    out = renderer.render(scene, depth=True, normals=True, ids=True)
    background = out["mesh"] == -1
    assert out["mesh"].dtype == np.int32 and out["triangle"].dtype == np.int32
    assert background[0, 0] and background.sum() > W * H / 4
    assert np.array_equal(np.isinf(out["depth"]), background)
    assert np.all(out["depth"][background] == np.inf)
    assert np.all(out["normal"][background] == 0)
    assert np.array_equal(out["triangle"] == -1, background)
    assert set(np.unique(out["triangle"])) == {-1, 0, 1}


def test_each_mesh_has_its_id(renderer, tmp_path):
    scene = machband.Scene.load(two_mesh_file(tmp_path))
    out = renderer.render(scene, ids=True)
    assert set(out) == {"color", "mesh", "triangle"}
    mesh = out["mesh"]
    assert set(np.unique(mesh)) == {-1, 0, 1}
    # The cube on the left, the sphere on the right, the background between them.
    assert set(np.unique(mesh[:, : W // 2])) == {-1, 0}
    assert set(np.unique(mesh[:, W // 2 :])) == {-1, 1}
    background = np.all(out["color"][..., :3] == out["color"][0, 0, :3], axis=-1)
    assert np.array_equal(mesh == -1, background)
    # A cube has 12 triangles, the sphere 16 * 8 * 2 at most.
    assert out["triangle"][mesh == 0].max() < 12
    assert 12 < out["triangle"][mesh == 1].max() < 256


# --- against the command line's EXR ------------------------------------------------------


def test_the_aovs_are_the_cli_exrs_layers(renderer, cli, tmp_path):
    exr = pytest.importorskip("OpenEXR", reason="the OpenEXR package reads the CLI's EXR")
    path = two_mesh_file(tmp_path, samples=4)
    out_path = tmp_path / "aovs.exr"
    subprocess.run([str(cli), "render", str(path), "-o", str(out_path),
                    "--aov", "depth,normal,mesh,triangle"], check=True, capture_output=True)
    f = exr.File(str(out_path), separate_channels=True)
    channels = {name: c.pixels for name, c in f.channels().items()}
    ours = renderer.render(machband.Scene.load(path), linear=True, depth=True, normals=True,
                           ids=True)
    assert np.array_equal(channels["Z"], ours["depth"])
    normal = np.stack([channels[f"N.{c}"] for c in "XYZ"], axis=-1)
    assert np.array_equal(normal, ours["normal"])
    assert np.array_equal(channels["mesh.id"].view(np.int32), ours["mesh"])
    assert np.array_equal(channels["triangle.id"].view(np.int32), ours["triangle"])
    rgba = np.stack([channels[c] for c in "RGBA"], axis=-1)
    assert np.array_equal(rgba, ours["color"])


# --- the same colour, the same AOVs -------------------------------------------------------


def spot_scene(samples):
    scene = machband.Scene.load(REPO / "assets" / "scenes" / "spot.toml")
    scene.width, scene.height, scene.samples = W, H, samples
    return scene


@pytest.mark.parametrize("linear", [False, True])
def test_the_colour_is_the_same_with_aovs(renderer, linear):
    prepared = renderer.prepare(spot_scene(4))
    plain = renderer.render(prepared, linear=linear)
    out = np.empty_like(plain)
    with_aovs = renderer.render(prepared, linear=linear, out=out, depth=True, normals=True,
                                ids=True)
    assert with_aovs["color"] is out
    assert np.array_equal(out, plain)
    assert np.array_equal(renderer.render(prepared, linear=linear, depth=True)["color"], plain)


def test_the_aovs_are_the_same_at_one_and_two_threads():
    one, two = machband.Renderer(threads=1), machband.Renderer(threads=2)
    for samples in (1, 4):
        scene = spot_scene(samples)
        a = one.render(scene, depth=True, normals=True, ids=True)
        b = two.render(scene, depth=True, normals=True, ids=True)
        for key in a:
            assert np.array_equal(a[key], b[key]), (samples, key)


def test_progress_reports_a_render_with_aovs(renderer):
    fractions = []
    out = renderer.render(spot_scene(1), depth=True, progress=fractions.append)
    assert fractions and fractions[-1] == 1.0 and fractions == sorted(fractions)
    assert np.isfinite(out["depth"]).any()


def test_an_exception_from_progress_stops_a_render_with_aovs(renderer):
    def stop(_):
        raise KeyError("stop here")

    with pytest.raises(KeyError, match="stop here"):
        renderer.render(spot_scene(1), ids=True, progress=stop)
    # The renderer renders as before.
    assert renderer.render(spot_scene(1), ids=True)["mesh"].max() == 1


def test_ctrl_c_stops_a_render_with_aovs(renderer):
    """SIGINT 50 ms into a long render with every AOV: KeyboardInterrupt, soon; then the
    same AOVs as before."""
    scene = machband.Scene.default()
    scene.samples = 16
    prepared = renderer.prepare(scene)
    start = time.perf_counter()
    full = renderer.render(prepared, depth=True, normals=True, ids=True)
    whole = time.perf_counter() - start
    assert whole > 0.3, f"the frame must be long enough to interrupt ({whole:.2f} s)"
    timer = threading.Timer(0.05, _thread.interrupt_main)
    start = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            renderer.render(prepared, depth=True, normals=True, ids=True)
    finally:
        timer.cancel()
    stopped = time.perf_counter() - start
    assert stopped < 0.8 * whole, f"stopped after {stopped:.2f} s of {whole:.2f} s"
    again = renderer.render(prepared, depth=True, normals=True, ids=True)
    for key in full:
        assert np.array_equal(again[key], full[key]), key
