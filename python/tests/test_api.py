"""Camera, lights and materials as dicts of the scene format's keys, the Prepared setters,
Scene.from_trimesh, OBJ files rendered directly, and the progress callable and Ctrl-C."""

import _thread
import sys
import threading
import time

import numpy as np
import pytest

import machband
from conftest import REPO

W, H = 96, 64


@pytest.fixture(scope="module")
def renderer():
    return machband.Renderer(threads=2)


def spot_scene():
    scene = machband.Scene.load(REPO / "assets" / "scenes" / "spot.toml")
    scene.width, scene.height = W, H
    return scene


def octahedron():
    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                  [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    return v, f


# --- dicts: the scene format's keys ---------------------------------------------------------


def test_from_mesh_keywords_are_the_attributes_set_after(renderer):
    v, f = octahedron()
    camera = {"eye": (0.5, 2.0, 4.0), "fov": 30}
    lights = [{"position": [1, 1, 1, 0], "diffuse": [1, 0.5, 0.2]},
              {"position": [0, 2, 2, 1], "attenuation": [1, 0.1, 0], "spot_cutoff_deg": 40,
               "spot_direction": [0, -1, -1]}]
    material = {"diffuse": [0.2, 0.6, 0.9], "specular": 0.5 * np.ones(3), "shininess": 30}
    a = machband.Scene.from_mesh(v, f, camera=camera, lights=lights, material=material,
                                 shading="gouraud", width=W, height=H, samples=4)
    b = machband.Scene.from_mesh(v, f)
    b.width, b.height, b.samples, b.shading = W, H, 4, "gouraud"
    b.camera = camera
    b.lights = lights
    b.materials = [material]
    assert (a.width, a.height, a.samples, a.shading) == (W, H, 4, "gouraud")
    assert a.camera == b.camera and a.lights == b.lights and a.materials == b.materials
    image = renderer.render(a)
    assert np.array_equal(image, renderer.render(b))
    assert a.camera["fov"] == 30 and a.camera["eye"] == [0.5, 2.0, 4.0]
    # numpy scalars and 0-d arrays are their numbers, numpy arrays lists.
    b.camera = {"fov": np.float32(30.0), "eye": np.array([0.5, 2.0, 4.0])}
    b.lights = [{**lights[0], "diffuse": [np.float64(1), np.float32(0.5), np.array(0.2)]},
                {**lights[1], "spot_cutoff_deg": np.int64(40)}]
    assert a.camera == b.camera and a.lights == b.lights
    assert a.materials[0]["name"] == "default" and a.materials[0]["shininess"] == 30


def test_a_camera_dict_keeps_what_it_leaves_out():
    v, f = octahedron()
    scene = machband.Scene.from_mesh(v, f)
    framing = scene.camera
    scene.camera = {"fov": 20}
    assert scene.camera == {**framing, "fov": 20}
    scene.camera = {"ortho_height": 3.0}
    assert scene.camera["ortho_height"] == 3.0 and scene.camera["fov"] is None
    scene.camera = framing  # None values are keys left out: the dict round-trips
    assert scene.camera == framing


def test_the_lights_of_a_file_round_trip(renderer):
    """A scene file's lights, materials and camera, read as dicts and set on another
    copy of it whose own were cleared: the same image."""
    source = spot_scene()
    expected = renderer.render(source)
    scene = spot_scene()
    scene.lights, scene.camera = [], {"eye": (9, 9, 9)}
    scene.materials = [{}] * len(source.materials)
    assert not np.array_equal(renderer.render(scene), expected)
    scene.lights, scene.materials = source.lights, source.materials
    scene.camera, scene.ambient = source.camera, source.ambient
    assert np.array_equal(renderer.render(scene), expected)
    kinds = {(light["position"][3], light.get("spot_cutoff_deg")) for light in source.lights}
    assert any(w == 1 and cutoff < 180 for w, cutoff in kinds), "spot.toml has a spot light"


def test_keys_left_out_take_the_formats_defaults():
    scene = machband.Scene.default()
    scene.lights = [{}, {"position": [0, 3, 0, 1]}]
    assert scene.lights[0] == {"position": [0.0, 0.0, 1.0, 0.0], "ambient": [0.0] * 3,
                               "diffuse": [1.0] * 3, "specular": [1.0] * 3}
    assert scene.lights[1] == {
        "position": [0.0, 3.0, 0.0, 1.0], "ambient": [0.0] * 3, "diffuse": [1.0] * 3,
        "specular": [1.0] * 3, "attenuation": [1.0, 0.0, 0.0],
        "spot_direction": [0.0, 0.0, -1.0], "spot_exponent": 0.0, "spot_cutoff_deg": 180.0,
    }
    names = [m["name"] for m in scene.materials]
    scene.materials = [{}] * len(names)
    assert [m["name"] for m in scene.materials] == names, "a dict without a name keeps it"
    assert scene.materials[1] == {
        "name": names[1], "ambient": [0.2] * 3, "diffuse": [0.8] * 3, "specular": [0.0] * 3,
        "emission": [0.0] * 3, "shininess": 0.0, "specular_weight": "constant",
    }
    scene.ambient = (0.1, 0.2, 0.3)
    assert scene.ambient == [0.1, 0.2, 0.3]


def test_errors_name_the_key_a_file_names(tmp_path):
    """The same bad light in a scene file and in a dict: the same key and message."""
    bad = tmp_path / "bad.toml"
    bad.write_text("format = 1\n[[light]]\n[[light]]\nposition = [0, 1, 0, 1]\n"
                   "spot_cutoff_deg = 120.0\n")
    with pytest.raises(machband.SceneError) as from_file:
        machband.Scene.load(bad)
    scene = machband.Scene.default()
    lights = scene.lights
    with pytest.raises(machband.SceneError) as from_dict:
        scene.lights = [{}, {"position": [0, 1, 0, 1], "spot_cutoff_deg": 120.0}]
    assert from_dict.value.key == from_file.value.key == "light[1].spot_cutoff_deg"
    assert str(from_dict.value) == str(from_file.value).split(": ", 1)[1]
    assert scene.lights == lights, "nothing changes on an error"


@pytest.mark.parametrize(
    "attribute, value, key",
    [
        ("lights", [{"position": [0, 0, 1, 0], "spot_exponent": 2}], "light[0].spot_exponent"),
        ("lights", [{"position": [0, 0, 1, 2]}], "light[0].position"),
        ("lights", [{"colour": [1, 1, 1]}], "light[0].colour"),
        ("lights", [{"diffuse": [1, float("nan"), 1]}], "light[0].diffuse"),
        ("lights", [{"position": [0, 0, 0, 1], "area": {"samples": [0, 2]}}],
         "light[0].area.samples"),
        ("materials", [{}, {"shininess": -1}], "material[1].shininess"),
        ("materials", [{"specular_weight": "fresnel"}], "material[0].specular_weight"),
        ("materials", [{"name": "a"}, {"name": "a"}], "material[1].name"),
        ("camera", {"fov": 180}, "camera.fov"),
        ("camera", {"near": -1.0}, "camera.near"),
        ("camera", {"fov": 40, "ortho_height": 2}, "camera.ortho_height"),
        ("camera", {"eye": [0, 0, 1, 2]}, "camera.eye"),
        ("ambient", [1, 1], "ambient.color"),
    ],
)
def test_bad_values_are_scene_errors_naming_the_key(attribute, value, key):
    scene = machband.Scene.default()
    before = getattr(scene, attribute)
    with pytest.raises(machband.SceneError) as e:
        setattr(scene, attribute, value)
    assert e.value.key == key and str(e.value).startswith(key + ":")
    assert isinstance(e.value, ValueError)
    assert getattr(scene, attribute) == before


@pytest.mark.parametrize(
    "attribute, value, words",
    [
        ("lights", {"position": [0, 0, 1, 0]}, ["lights", "list of dicts"]),
        ("lights", [[0, 0, 1, 0]], ["light[0]", "dict"]),
        ("lights", [{1: 2}], ["light[0]", "strings"]),
        ("lights", [{"diffuse": object()}], ["light[0].diffuse", "object"]),
        ("camera", [1, 2, 3], ["camera", "dict"]),
        ("camera", {"fov": 30, "fovy_deg": 30}, ["fov", "fovy_deg"]),
    ],
)
def test_wrong_types_are_type_errors(attribute, value, words):
    scene = machband.Scene.default()
    with pytest.raises(TypeError) as e:
        setattr(scene, attribute, value)
    for w in words:
        assert w in str(e.value)


def test_a_material_index_the_meshes_lack_is_refused_at_the_render(renderer):
    scene = spot_scene()
    scene.materials = [{}]
    with pytest.raises(machband.SceneError, match=r"mesh\[\d+\]\.material"):
        renderer.render(scene)


# --- Prepared.set_lights, set_material ------------------------------------------------------


def test_prepared_lights_and_materials_are_a_fresh_prepare(renderer):
    scene = spot_scene()
    prepared = renderer.prepare(scene)
    assert prepared.lights == scene.lights and prepared.materials == scene.materials
    first = renderer.render(prepared)
    lights = [{"position": [2, 4, 3, 1], "diffuse": [0.9, 0.8, 0.6], "specular": [1, 1, 1],
               "spot_direction": [-2, -4, -3], "spot_cutoff_deg": 25, "spot_exponent": 8},
              {"position": [-1, 1, 1, 0], "diffuse": [0.2, 0.2, 0.3], "specular": [0, 0, 0]}]
    material = {"diffuse": [0.9, 0.1, 0.1], "specular": [0.6] * 3, "shininess": [10, 40, 80],
                "specular_weight": "schlick"}
    prepared.set_lights(lights)
    prepared.set_material(1, material)
    changed = renderer.render(prepared)
    scene.lights = lights
    materials = scene.materials
    materials[1] = {"name": materials[1]["name"], **material}
    scene.materials = materials
    assert prepared.lights == scene.lights and prepared.materials == scene.materials
    assert np.array_equal(changed, renderer.render(renderer.prepare(scene)))
    assert not np.array_equal(changed, first)
    # A different number of lights (none), and back.
    prepared.set_lights([])
    assert prepared.lights == []
    prepared.set_lights(spot_scene().lights)
    prepared.set_material(1, spot_scene().materials[1])
    assert np.array_equal(renderer.render(prepared), first)


def test_prepared_setters_refuse_and_change_nothing(renderer):
    prepared = renderer.prepare(spot_scene())
    lights, materials = prepared.lights, prepared.materials
    with pytest.raises(machband.SceneError) as e:
        prepared.set_lights([{}, {"position": [0, 1, 0, 1], "attenuation": [0, 0, -1]}])
    assert e.value.key == "light[1].attenuation"
    n = len(materials)
    with pytest.raises(machband.SceneError) as e:
        prepared.set_material(n - 1, {"shininess": 1e6})
    assert e.value.key == f"material[{n - 1}].shininess"
    with pytest.raises(machband.SceneError) as e:
        prepared.set_material(n, {})
    assert e.value.key == f"material[{n}]"
    with pytest.raises(machband.SceneError, match="projection"):
        prepared.set_camera(ortho_height=2.0)
    assert prepared.lights == lights and prepared.materials == materials


def test_prepared_set_camera_takes_near_and_far(renderer):
    prepared = renderer.prepare(spot_scene())
    camera = prepared.camera
    prepared.set_camera(near=camera["near"] * 2, far=camera["far"] / 2)
    assert prepared.camera == {**camera, "near": camera["near"] * 2, "far": camera["far"] / 2}
    with pytest.raises(machband.SceneError) as e:
        prepared.set_camera(near=camera["far"])
    assert e.value.key.startswith("camera.")


# --- trimesh ----------------------------------------------------------------------------------

trimesh = pytest.importorskip("trimesh")


def test_a_trimesh_is_from_mesh_of_its_arrays(renderer):
    for mesh in (trimesh.creation.box(extents=(1, 2, 3)), trimesh.creation.icosphere(2)):
        expected = renderer.render(machband.Scene.from_mesh(mesh.vertices, mesh.faces,
                                                            width=W, height=H))
        image = renderer.render(machband.Scene.from_trimesh(mesh, width=W, height=H))
        assert np.array_equal(image, expected)
        assert image[H // 2, W // 2, :3].any()


def test_trimesh_vertex_normals_held_are_used(renderer):
    mesh = trimesh.creation.icosphere(1)
    normals = np.asarray(mesh.vertex_normals)  # computed now: held in trimesh's cache
    image = renderer.render(machband.Scene.from_trimesh(mesh, width=W, height=H))
    expected = machband.Scene.from_mesh(mesh.vertices, mesh.faces, normals, width=W, height=H)
    assert np.array_equal(image, renderer.render(expected))


def test_a_trimesh_scene_is_its_meshes_transformed(renderer):
    box = trimesh.creation.box()
    ball = trimesh.creation.icosphere(2, radius=0.7)
    moved = trimesh.transformations.translation_matrix([2.5, 0.5, 0])
    turned = trimesh.transformations.rotation_matrix(0.6, [0, 1, 0], [0, 0, 0])
    tscene = trimesh.Scene()
    tscene.add_geometry(box, transform=turned)
    tscene.add_geometry(ball, transform=moved)
    scene = machband.Scene.from_trimesh(tscene, width=W, height=H)
    assert scene.triangles == len(box.faces) + len(ball.faces)
    # The same triangles through from_mesh: both transformed meshes in one array (each
    # vertex's normal is its own mesh's average either way: they share no vertex).
    v = np.vstack([trimesh.transform_points(box.vertices, turned),
                   trimesh.transform_points(ball.vertices, moved)])
    f = np.vstack([box.faces, ball.faces + len(box.vertices)])
    expected = renderer.render(machband.Scene.from_mesh(v, f, width=W, height=H))
    assert np.array_equal(renderer.render(scene), expected)


def test_a_mirroring_transform_keeps_front_faces_front(renderer):
    """A trimesh.Scene node scaled by -1 in x: the mesh mirrored with its winding
    reversed (front faces stay front faces, as a [[mesh]]'s mirroring scale gives)."""
    box = trimesh.creation.box(extents=(1, 2, 3))
    tscene = trimesh.Scene()
    tscene.add_geometry(box, transform=np.diag([-1.0, 1.0, 1.0, 1.0]))
    mirrored = renderer.render(machband.Scene.from_trimesh(tscene, width=W, height=H))
    v = box.vertices * [-1.0, 1.0, 1.0]
    expected = renderer.render(machband.Scene.from_mesh(v, box.faces[:, [0, 2, 1]],
                                                        width=W, height=H))
    assert np.array_equal(mirrored, expected)
    inside_out = renderer.render(machband.Scene.from_mesh(v, box.faces, width=W, height=H))
    assert not np.array_equal(mirrored, inside_out)


def test_trimesh_simple_colours_become_materials():
    box = trimesh.creation.box()
    box.visual.face_colors = [255, 0, 51, 255]
    ball = trimesh.creation.icosphere(1)
    ball.visual.vertex_colors = np.where(np.arange(len(ball.vertices))[:, None] % 2,
                                         [0, 255, 0, 255], [0, 0, 255, 255])
    tscene = trimesh.Scene([box, ball, trimesh.creation.icosphere(1)])
    scene = machband.Scene.from_trimesh(tscene)
    materials = scene.materials
    assert len(materials) == 2, "one colour: a material; varying and none: the default"
    assert materials[1]["diffuse"] == [1.0, 0.0, 0.2] == materials[1]["ambient"]
    assert scene.triangles == len(box.faces) + 2 * len(ball.faces)


def test_from_trimesh_refuses_other_objects():
    with pytest.raises(TypeError, match="trimesh.Trimesh or a trimesh.Scene"):
        machband.Scene.from_trimesh(np.zeros((3, 3)))


def test_from_trimesh_without_trimesh_is_an_import_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "trimesh", None)
    with pytest.raises(ImportError, match="pip install trimesh"):
        machband.Scene.from_trimesh(object())


# --- OBJ files ----------------------------------------------------------------------------------


def read_obj(path):
    """The vertices and triangles of an OBJ of `v` lines and triangle `f` lines."""
    v, f = [], []
    for line in path.read_text().splitlines():
        parts = line.split()
        if parts[:1] == ["v"]:
            v.append([float(x) for x in parts[1:4]])
        elif parts[:1] == ["f"]:
            f.append([int(p.split("/")[0]) - 1 for p in parts[1:4]])
    return np.array(v), np.array(f)


def test_the_bunny_obj_is_from_mesh_of_its_arrays(renderer):
    path = REPO / "assets" / "models" / "bunny.obj"
    scene = machband.Scene.load(path)
    v, f = read_obj(path)
    assert scene.triangles == len(f) == 3674
    assert (scene.width, scene.height, scene.shading) == (1920, 1080, "phong")
    expected = machband.Scene.from_mesh(v, f, width=W, height=H)
    scene.width, scene.height = W, H
    assert scene.camera == expected.camera and scene.lights == expected.lights
    image = renderer.render(scene)
    assert np.array_equal(image, renderer.render(expected))
    assert image[H // 2, W // 2, :3].any()


def test_an_obj_with_its_mtl(renderer, tmp_path):
    (tmp_path / "two.mtl").write_text(
        "newmtl red\nKd 1 0 0\nKa 0 0 0\nnewmtl green\nKd 0 1 0\nKa 0 0 0\n")
    (tmp_path / "two.obj").write_text(
        "mtllib two.mtl\n"
        "v -2 -1 0\nv 0 -1 0\nv 0 1 0\nv -2 1 0\nv 2 -1 0\nv 2 1 0\n"
        "usemtl red\nf 1 2 3 4\nusemtl green\nf 2 5 6 3\n")
    scene = machband.Scene.load(tmp_path / "two.obj")
    scene.width, scene.height = W, H
    assert [m["name"] for m in scene.materials][1:] == ["red", "green"]
    assert scene.triangles == 4
    scene.camera = {"eye": (0, 0, 6), "target": (0, 0, 0)}
    scene.lights = [{"position": [0, 0, 1, 0]}]
    image = renderer.render(scene)
    left, right = image[H // 2, W // 2 - 10, :3], image[H // 2, W // 2 + 10, :3]
    assert left[0] > 200 and left[1] == 0 and right[1] > 200 and right[0] == 0


def test_a_small_defect_is_a_warning_and_strict_refuses_it(renderer, tmp_path):
    quad = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
    (tmp_path / "bad.obj").write_text(quad + "usemtl nowhere\nf 1 2 3\nf 1 3 4\n")
    (tmp_path / "good.obj").write_text(quad + "f 1 2 3\nf 1 3 4\n")
    scene = machband.Scene.load(tmp_path / "bad.obj")
    assert len(scene.warnings) == 1 and '"nowhere" (line 5)' in scene.warnings[0]
    good = machband.Scene.load(tmp_path / "good.obj", strict=True)
    assert good.warnings == []
    for s in (scene, good):
        s.width, s.height = W, H
    assert np.array_equal(renderer.render(scene), renderer.render(good))
    with pytest.raises(machband.SceneError, match="strict.*nowhere"):
        machband.Scene.load(tmp_path / "bad.obj", strict=True)


def test_an_obj_that_cannot_be_read(tmp_path):
    with pytest.raises(OSError, match="missing.obj"):
        machband.Scene.load(tmp_path / "missing.obj")
    (tmp_path / "bad.obj").write_text("v 0 0 0\nf 1 2 3\n")
    with pytest.raises(machband.SceneError, match="bad.obj"):
        machband.Scene.load(tmp_path / "bad.obj")


# --- progress and Ctrl-C ------------------------------------------------------------------------


def big_scene():
    """A frame of about a second on two threads: the default scene, 16 samples."""
    scene = machband.Scene.default()
    scene.samples = 16
    return scene


def test_progress_fractions_rise_to_one(renderer):
    prepared = renderer.prepare(spot_scene())
    seen = []
    image = renderer.render(prepared, progress=seen.append)
    assert np.array_equal(image, renderer.render(prepared))
    assert seen[0] == 0.0 and seen[-1] == 1.0
    assert all(a < b for a, b in zip(seen, seen[1:])), seen
    assert all(isinstance(x, float) for x in seen)


def test_an_exception_from_progress_stops_the_render(renderer):
    scene = machband.Scene.default()
    scene.width, scene.height = 640, 512  # 8 rows of tiles
    prepared = renderer.prepare(scene)
    expected = renderer.render(prepared)
    seen = []

    def stop_halfway(fraction):
        seen.append(fraction)
        if fraction >= 0.5:
            raise KeyboardInterrupt

    out = np.zeros_like(expected)
    with pytest.raises(KeyboardInterrupt):
        renderer.render(prepared, out=out, progress=stop_halfway)
    assert 0.5 <= seen[-1] < 1.0 and not np.array_equal(out, expected)
    assert np.array_equal(renderer.render(prepared), expected), "renders as before after"

    def fail(fraction):
        raise ValueError(f"no thanks at {fraction}")

    with pytest.raises(ValueError, match="no thanks at 0.0"):
        renderer.render(scene, progress=fail)
    with pytest.raises(TypeError, match="progress"):
        renderer.render(prepared, progress=3)
    assert np.array_equal(renderer.render(prepared, out=out), expected)


def test_ctrl_c_stops_a_long_render(renderer):
    """SIGINT (as Ctrl-C gives it, through Python's handler) 50 ms into a long render,
    without a progress callable: KeyboardInterrupt, soon; the renderer then renders as
    before."""
    prepared = renderer.prepare(big_scene())
    start = time.perf_counter()
    full = renderer.render(prepared)
    whole = time.perf_counter() - start
    assert whole > 0.3, f"the frame must be long enough to interrupt ({whole:.2f} s)"
    timer = threading.Timer(0.05, _thread.interrupt_main)
    start = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            renderer.render(prepared)
    finally:
        timer.cancel()
    stopped = time.perf_counter() - start
    assert stopped < 0.8 * whole, f"stopped after {stopped:.2f} s of {whole:.2f} s"
    assert np.array_equal(renderer.render(prepared), full)
