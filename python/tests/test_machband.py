"""The Python package against the command line (same bytes), its numpy checks, prepared
scenes, threads and memory."""

import threading

import numpy as np
import pytest

import machband

W, H = 160, 90


@pytest.fixture(scope="module")
def renderer():
    return machband.Renderer(threads=2)


def small_default(width=W, height=H):
    scene = machband.Scene.default()
    scene.width, scene.height = width, height
    return scene


def cube():
    """A unit cube: 8 vertices, 12 counter-clockwise triangles."""
    v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=np.float64)
    f = np.array([
        [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
        [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],
    ], dtype=np.int64)
    return v, f


def mesh_scene(v, f, normals=None):
    scene = machband.Scene.from_mesh(v, f, normals)
    scene.width, scene.height = 64, 48
    return scene


# --- the same bytes as the command line -------------------------------------------------


def test_default_scene_is_the_cli_png(renderer, cli_render):
    expected = cli_render("--width", W, "--height", H)
    image = renderer.render(small_default())
    assert image.dtype == np.uint8 and image.shape == (H, W, 4)
    assert np.array_equal(image, expected)
    # Through a prepared scene and into the caller's array: the same bytes.
    prepared = renderer.prepare(small_default())
    out = np.zeros((H, W, 4), dtype=np.uint8)
    assert renderer.render(prepared, out=out) is out
    assert np.array_equal(out, expected)


def test_loaded_scene_is_the_cli_png(renderer, cli_render):
    path = machband_repo() / "assets" / "scenes" / "spot.toml"
    expected = cli_render(path, "--width", 96, "--height", 64)
    scene = machband.Scene.load(str(path))
    scene.width, scene.height = 96, 64
    assert np.array_equal(renderer.render(scene), expected)


@pytest.mark.parametrize("name", ["camera_lights.glb", "cube_trs.glb"])
def test_gltf_rendered_directly_is_the_cli_png(renderer, cli_render, name):
    path = machband_repo() / "tests" / "data" / "gltf" / name
    expected = cli_render(path, "--width", 80, "--height", 60)
    scene = machband.Scene.load(path)
    scene.width, scene.height = 80, 60
    assert np.array_equal(renderer.render(scene), expected)


def machband_repo():
    from conftest import REPO

    return REPO


def test_linear_is_float32_with_alpha_one(renderer):
    image = renderer.render(small_default(), linear=True)
    assert image.dtype == np.float32 and image.shape == (H, W, 4)
    assert np.all(image[..., 3] == 1.0)
    assert np.all(np.isfinite(image)) and image[..., :3].max() > 0.0


# --- numpy inputs -----------------------------------------------------------------------


@pytest.mark.parametrize("vdtype", [np.float32, np.float64])
@pytest.mark.parametrize("fdtype", [np.int32, np.int64, np.uint32])
def test_every_accepted_dtype_gives_the_same_image(renderer, vdtype, fdtype):
    v, f = cube()
    reference = renderer.render(mesh_scene(v, f))
    image = renderer.render(mesh_scene(v.astype(vdtype), f.astype(fdtype)))
    assert np.array_equal(image, reference)
    assert reference[24, 32, :3].any(), "the framing camera sees the cube"


def test_strided_inputs_are_read_as_their_values(renderer):
    v, f = cube()
    wide = np.zeros((8, 6))
    wide[:, ::2] = v
    assert np.array_equal(
        renderer.render(mesh_scene(wide[:, ::2], np.asfortranarray(f))),
        renderer.render(mesh_scene(v, f)),
    )


def test_given_normals_are_normalised(renderer):
    v, f = cube()
    n = v / np.linalg.norm(v, axis=1, keepdims=True)
    a = renderer.render(mesh_scene(v, f, n))
    b = renderer.render(mesh_scene(v, f, (3.0 * n).astype(np.float32)))
    assert np.abs(a.astype(int) - b.astype(int)).max() <= 1


@pytest.mark.parametrize(
    "vertices, faces, error, words",
    [
        (lambda v: v.astype(np.int64), lambda f: f, TypeError, ["vertices", "int64", "float32"]),
        (lambda v: v.astype(np.float16), lambda f: f, TypeError, ["vertices", "float16"]),
        (lambda v: v, lambda f: f.astype(np.float64), TypeError, ["faces", "float64", "int32"]),
        (lambda v: v, lambda f: f.astype(np.uint8), TypeError, ["faces", "uint8"]),
        (lambda v: v, lambda f: f.astype(np.int16), TypeError, ["faces", "int16"]),
        (lambda v: v.tolist(), lambda f: f, TypeError, ["vertices", "numpy array"]),
        (lambda v: v[:, :2], lambda f: f, ValueError, ["vertices", "(N, 3)", "[8, 2]"]),
        (lambda v: v.ravel(), lambda f: f, ValueError, ["vertices", "[24]"]),
        (lambda v: v, lambda f: f.reshape(6, 6), ValueError, ["faces", "[6, 6]"]),
    ],
)
def test_rejected_arrays_name_the_argument(vertices, faces, error, words):
    v, f = cube()
    with pytest.raises(error) as e:
        machband.Scene.from_mesh(vertices(v), faces(f))
    for w in words:
        assert w in str(e.value)


def test_indices_out_of_range_name_the_index():
    v, f = cube()
    f[3, 2] = 8
    with pytest.raises(ValueError, match=r"faces\[3, 2\] = 8 .*8 vertices"):
        machband.Scene.from_mesh(v, f)
    f[3, 2] = -1
    with pytest.raises(ValueError, match=r"faces\[3, 2\] = -1"):
        machband.Scene.from_mesh(v, f)


def test_bad_values_name_the_row():
    v, f = cube()
    v[5, 1] = np.nan
    with pytest.raises(ValueError, match=r"vertices\[5\]"):
        machband.Scene.from_mesh(v, f)
    v, f = cube()
    n = np.ones_like(v)
    n[2] = 0.0
    with pytest.raises(ValueError, match=r"normals\[2\]"):
        machband.Scene.from_mesh(v, f, n)
    with pytest.raises(ValueError, match=r"normals: expected shape \(8, 3\)"):
        machband.Scene.from_mesh(v, f, n[:7])


# --- out= ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "make, linear, words",
    [
        (lambda: np.zeros((H, W + 1, 4), np.uint8), False, ["shape", "[90, 161, 4]", "[90, 160, 4]"]),
        (lambda: np.zeros((H, W, 3), np.uint8), False, ["shape"]),
        (lambda: np.zeros((H * W * 4,), np.uint8), False, ["shape"]),
        (lambda: np.zeros((H, W, 4), np.float32), False, ["dtype float32", "uint8"]),
        (lambda: np.zeros((H, W, 4), np.uint8), True, ["dtype uint8", "float32"]),
        (lambda: np.zeros((H, W, 4), np.float64), True, ["dtype float64"]),
        (lambda: np.zeros((H, 2 * W, 4), np.uint8)[:, ::2], False, ["C-contiguous"]),
        (lambda: np.asfortranarray(np.zeros((H, W, 4), np.uint8)), False, ["C-contiguous"]),
        (lambda: np.zeros((H, W, 4), np.uint8).tolist(), False, ["numpy array"]),
    ],
)
def test_out_that_does_not_fit_is_refused(renderer, make, linear, words):
    out = make()
    with pytest.raises(ValueError) as e:
        renderer.render(small_default(), linear=linear, out=out)
    for w in words:
        assert w in str(e.value)


def test_out_read_only_is_refused(renderer):
    out = np.zeros((H, W, 4), np.uint8)
    out.flags.writeable = False
    with pytest.raises(ValueError, match="out"):
        renderer.render(small_default(), out=out)


def test_out_is_written_in_place(renderer):
    prepared = renderer.prepare(small_default())
    out = np.zeros((H, W, 4), np.float32)
    result = renderer.render(prepared, linear=True, out=out)
    assert result is out
    assert np.array_equal(out, renderer.render(prepared, linear=True))


# --- prepared scenes --------------------------------------------------------------------


def test_camera_change_and_back(renderer):
    prepared = renderer.prepare(small_default())
    first = renderer.render(prepared)
    camera = prepared.camera
    prepared.set_camera(eye=(camera["eye"][0] + 2.0, camera["eye"][1], camera["eye"][2]), fov=40)
    moved = renderer.render(prepared)
    assert not np.array_equal(moved, first)
    assert prepared.camera["fov"] == 40
    prepared.set_camera(eye=camera["eye"], fov=camera["fov"])
    assert np.array_equal(renderer.render(prepared), first)
    assert prepared.camera == camera


def test_bad_camera_is_a_scene_error_and_changes_nothing(renderer):
    prepared = renderer.prepare(small_default())
    before = prepared.camera
    with pytest.raises(machband.SceneError) as e:
        prepared.set_camera(fov=180)
    assert isinstance(e.value, ValueError)
    assert "fov" in str(e.value)
    assert prepared.camera == before
    with pytest.raises(machband.SceneError):
        prepared.set_camera(up=before["target"], eye=before["target"])


# --- errors -------------------------------------------------------------------------------


def test_scene_errors_carry_the_library_message(renderer, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("format = 1\n[output]\nwidht = 3\n")
    with pytest.raises(machband.SceneError) as e:
        machband.Scene.load(bad)
    assert "bad.toml:3" in str(e.value) and "widht" in str(e.value)
    assert isinstance(e.value, ValueError)
    with pytest.raises(OSError, match="missing.toml"):
        machband.Scene.load(tmp_path / "missing.toml")
    scene = small_default()
    scene.width = 0
    with pytest.raises(machband.SceneError, match="output.width") as e:
        renderer.render(scene)
    assert e.value.key == "output.width"
    scene.width, scene.samples = W, 3
    with pytest.raises(machband.SceneError, match="samples"):
        renderer.prepare(scene)
    with pytest.raises(TypeError, match="Scene or a machband.Prepared"):
        renderer.render(np.zeros(3))


def test_the_readme_example_runs():
    readme = (machband_repo() / "README.md").read_text()
    section = readme[readme.index("## From Python") :]
    code = section[section.index("```python\n") + 10 : section.index("```\n", 10)]
    names = {}
    exec(compile(code, "README.md (From Python)", "exec"), names)
    image = names["image"]
    assert image.shape == (480, 640, 4) and image[..., :3].any()


def test_everything_has_a_docstring():
    for cls in (machband.Scene, machband.Renderer, machband.Prepared, machband.SceneError):
        assert cls.__doc__, cls
        for name, member in vars(cls).items():
            if not name.startswith("_"):
                assert member.__doc__, f"{cls.__name__}.{name}"
    assert machband.__doc__


# --- threads --------------------------------------------------------------------------------


def test_a_renderer_shared_by_threads_refuses_or_serialises():
    renderer = machband.Renderer(threads=2)
    scene = small_default(640, 360)
    scene.samples = 16
    prepared = renderer.prepare(scene)
    expected = renderer.render(prepared)
    results, start = [], threading.Barrier(2)

    def work():
        start.wait()
        for _ in range(6):
            try:
                results.append(np.array_equal(renderer.render(prepared), expected))
            except RuntimeError as e:
                assert "another thread" in str(e)
                results.append("busy")

    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(results) == 12
    assert all(r is True or r == "busy" for r in results), results
    assert results.count(True) >= 6, "each render that ran gives the same bytes"


def test_a_camera_change_during_a_render_is_refused_or_done():
    """set_camera from one thread while another renders the same Prepared: each change
    either happens (between renders) or raises RuntimeError; every render is one of the
    two views' bytes."""
    renderer = machband.Renderer(threads=2)
    scene = small_default(320, 180)
    scene.samples = 16
    prepared = renderer.prepare(scene)
    eye = prepared.camera["eye"]
    other = (eye[0] + 1.0, eye[1], eye[2])
    views = [renderer.render(prepared)]
    prepared.set_camera(eye=other)
    views.append(renderer.render(prepared))
    prepared.set_camera(eye=eye)
    done, renders = threading.Event(), []

    def render():
        while not done.is_set():
            image = renderer.render(prepared)
            renders.append(any(np.array_equal(image, v) for v in views))

    worker = threading.Thread(target=render)
    worker.start()
    outcomes = []
    try:
        for k in range(200):
            try:
                prepared.set_camera(eye=other if k % 2 else eye)
                outcomes.append("set")
            except RuntimeError as e:
                assert "Prepared" in str(e)
                outcomes.append("busy")
    finally:
        done.set()
        worker.join()
    assert renders and all(renders)
    assert len(outcomes) == 200


def test_the_gil_is_released_while_rendering():
    """Another Python thread runs while a frame renders (it counts meanwhile)."""
    renderer = machband.Renderer(threads=1)
    scene = small_default(640, 360)
    scene.samples = 16
    prepared = renderer.prepare(scene)
    done, ticks = threading.Event(), [0]

    def count():
        while not done.is_set():
            ticks[0] += 1

    counter = threading.Thread(target=count)
    counter.start()
    try:
        before = ticks[0]
        renderer.render(prepared)
        during = ticks[0] - before
    finally:
        done.set()
        counter.join()
    assert during > 0


# --- memory -------------------------------------------------------------------------------


def rss_bytes():
    with open("/proc/self/statm") as f:
        import os

        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def test_memory_does_not_grow_over_1000_renders():
    """1,000 renders of 64 x 48 frames of a mesh from numpy arrays (a fresh array each,
    12 KiB; the camera moved each time; every 10th from the Scene, prepared afresh): the
    resident set grows by less than 4 MiB after a warm-up of 50, where keeping each
    frame's array alone would add 12 MiB."""
    renderer = machband.Renderer(threads=2)
    scene = mesh_scene(*cube())
    prepared = renderer.prepare(scene)
    eye = prepared.camera["eye"]

    def frame(k):
        prepared.set_camera(eye=(eye[0] + 0.001 * (k % 7), eye[1], eye[2]))
        image = renderer.render(scene if k % 10 == 0 else prepared)
        assert image.shape == (48, 64, 4)

    for k in range(50):
        frame(k)
    before = rss_bytes()
    for k in range(1000):
        frame(k)
    grown = rss_bytes() - before
    assert grown < 4 << 20, f"RSS grew by {grown / 2**20:.1f} MiB over 1,000 renders"
