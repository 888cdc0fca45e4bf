#!/usr/bin/env python3
"""Writes the glTF test files of tests/gltf.rs with pygltflib (a tool no one here wrote),
and beside each the same geometry as an OBJ file and the two scene files that
tests/gltf.rs renders and compares: NAME.toml names the glTF, NAME-obj.toml the OBJ with
the node transform as translate/rotate_deg/scale and the glTF material as the scene
format's material (the mapping of docs/scene-format.md).

For the files rendered directly (tests/gltf_scene.rs: `Scene::from_gltf`, `machband
render NAME.glb`), NAME-scene.toml is the scene the file is, in the TOML format: its mesh
by `gltf = ...`, its camera and KHR_lights_punctual lights, or the framing camera and the
default rig, by the mapping of docs/scene-format.md (glTF files rendered directly),
computed here in f64 in the same operation order, so the two render byte for byte alike.

Run: pip install pygltflib==1.16.5 && python3 tests/data/gltf/make.py (from the repository
root; rewrites the files in tests/data/gltf/)."""

import math
import os
import struct

from pygltflib import (GLTF2, Accessor, Asset, Attributes, Buffer, BufferView, Camera,
                       Material, Mesh, Node, Orthographic, PbrMetallicRoughness,
                       Perspective, Primitive, Scene, Skin)

HERE = os.path.dirname(os.path.abspath(__file__))
FLOAT, U16, U32 = 5126, 5123, 5125


def f32(x):
    """x rounded to the nearest f32, as the reader sees it."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def cube():
    """24 vertices (4 per face, outward normals), 12 triangles CCW from outside."""
    pos, nrm, tri = [], [], []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = [0.0, 0.0, 0.0]
            n[axis] = sign
            u = [0.0] * 3
            v = [0.0] * 3
            u[(axis + 1) % 3] = 1.0
            v[(axis + 2) % 3] = 1.0
            if sign < 0:
                u, v = v, u
            base = len(pos)
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                pos.append([0.5 * (n[k] + a * u[k] + b * v[k]) for k in range(3)])
                nrm.append(n)
            tri += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return pos, nrm, tri


class Blob:
    """One buffer's bytes with its views and accessors."""

    def __init__(self, g):
        self.g, self.data = g, b""

    def add(self, values, ctype, kind, target):
        fmt = {FLOAT: "f", U16: "H", U32: "I"}[ctype]
        flat = [x for v in values for x in (v if isinstance(v, list) else [v])]
        raw = struct.pack("<%d%s" % (len(flat), fmt), *flat)
        while len(self.data) % 4:
            self.data += b"\0"
        self.g.bufferViews.append(BufferView(buffer=0, byteOffset=len(self.data),
                                             byteLength=len(raw), target=target))
        self.data += raw
        acc = Accessor(bufferView=len(self.g.bufferViews) - 1, componentType=ctype,
                       count=len(values), type=kind)
        if kind == "VEC3" and ctype == FLOAT:
            acc.min = [min(v[k] for v in values) for k in range(3)]
            acc.max = [max(v[k] for v in values) for k in range(3)]
        self.g.accessors.append(acc)
        return len(self.g.accessors) - 1


def material(g, base, metallic, roughness, emissive):
    g.materials.append(Material(
        name="m%d" % len(g.materials),
        pbrMetallicRoughness=PbrMetallicRoughness(baseColorFactor=base + [1.0],
                                                  metallicFactor=metallic,
                                                  roughnessFactor=roughness),
        emissiveFactor=emissive))
    return len(g.materials) - 1


def toml_material(base, metallic, roughness, emissive):
    """The scene format's material for the glTF factors (docs/scene-format.md)."""
    b = [f32(x) for x in base]
    m, r = f32(metallic), f32(roughness)
    a2 = r ** 4
    shin = min(2.0 / a2 - 2.0, 10000.0) if a2 > 0 else 10000.0
    spec = [0.04 * (1.0 - m) + x * m for x in b]
    fmt = lambda v: "[%s]" % ", ".join(repr(x) for x in v)
    return ("[[material]]\nname = \"m\"\nambient = %s\ndiffuse = %s\nspecular = %s\n"
            "emission = %s\nshininess = %r\nspecular_weight = \"schlick\"\n"
            % (fmt(b), fmt([(1.0 - m) * x for x in b]), fmt(spec),
               fmt([f32(x) for x in emissive]), shin))


HEAD = """format = 1
[output]
width = 96
height = 72
[render]
shading = "phong"
[camera]
eye = [2.5, 2.0, 4.0]
target = [0.0, 0.0, 0.0]
[[light]]
position = [3.0, 4.0, 5.0, 1.0]
"""


def write_obj(name, pos, nrm, tri):
    with open(os.path.join(HERE, name + ".obj"), "w") as f:
        f.write("# written by make.py: the geometry of %s's glTF\n" % name)
        for p in pos:
            f.write("v %r %r %r\n" % tuple(f32(x) for x in p))
        for n in nrm or []:
            f.write("vn %r %r %r\n" % tuple(f32(x) for x in n))
        for t in tri:
            if nrm:
                f.write("f %s\n" % " ".join("%d//%d" % (i + 1, i + 1) for i in t))
            else:
                f.write("f %s\n" % " ".join(str(i + 1) for i in t))


def write_scenes(name, gltf_file, mesh_keys, mat):
    with open(os.path.join(HERE, name + ".toml"), "w") as f:
        f.write(HEAD + "[[mesh]]\ngltf = \"%s\"\n" % gltf_file)
    with open(os.path.join(HERE, name + "-obj.toml"), "w") as f:
        f.write(HEAD + mat + "[[mesh]]\nobj = \"%s.obj\"\nmaterial = \"m\"\n%s"
                % (name, mesh_keys))


def cube_trs():
    """A GLB: an indexed cube with normals in a node of translation, rotation, scale."""
    pos, nrm, tri = cube()
    g = GLTF2(asset=Asset(generator="pygltflib (machband tests/data/gltf/make.py)"))
    blob = Blob(g)
    p = blob.add(pos, FLOAT, "VEC3", 34962)
    n = blob.add(nrm, FLOAT, "VEC3", 34962)
    i = blob.add([x for t in tri for x in t], U16, "SCALAR", 34963)
    fac = ([0.75, 0.5, 0.25], 0.0, 0.5, [0.0, 0.0, 0.0])
    mat = material(g, *fac)
    g.meshes.append(Mesh(primitives=[Primitive(attributes=Attributes(POSITION=p, NORMAL=n),
                                               indices=i, material=mat)]))
    half = math.radians(30.0) / 2
    g.nodes.append(Node(mesh=0, translation=[0.25, -0.5, 0.0],
                        rotation=[0.0, math.sin(half), 0.0, math.cos(half)],
                        scale=[1.5, 1.0, 0.75]))
    g.scenes.append(Scene(nodes=[0]))
    g.scene = 0
    g.buffers.append(Buffer(byteLength=len(blob.data)))
    g.set_binary_blob(blob.data)
    g.save_binary(os.path.join(HERE, "cube_trs.glb"))
    write_obj("cube_trs", pos, nrm, tri)
    write_scenes("cube_trs", "cube_trs.glb",
                 "translate = [0.25, -0.5, 0.0]\nrotate_deg = [0.0, 30.0, 0.0]\n"
                 "scale = [1.5, 1.0, 0.75]\n", toml_material(*fac))


def mirrored():
    """A .gltf with a .bin: non-indexed triangles without normals (the scene's rule),
    under a parent node's matrix (a translation) and a child's negative scale."""
    pos, _, tri = cube()
    flat = [pos[k] for t in tri for k in t]
    g = GLTF2(asset=Asset(generator="pygltflib (machband tests/data/gltf/make.py)"))
    blob = Blob(g)
    p = blob.add(flat, FLOAT, "VEC3", 34962)
    fac = ([0.25, 0.5, 1.0], 1.0, 0.25, [0.0625, 0.0, 0.0])
    mat = material(g, *fac)
    g.meshes.append(Mesh(primitives=[Primitive(attributes=Attributes(POSITION=p),
                                               material=mat)]))
    g.nodes.append(Node(matrix=[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0.5, 0.25, -0.5, 1],
                        children=[1]))
    g.nodes.append(Node(mesh=0, scale=[-1.0, 1.0, 1.0]))
    g.scenes.append(Scene(nodes=[0]))
    g.scene = 0
    g.buffers.append(Buffer(byteLength=len(blob.data), uri="mirrored.bin"))
    with open(os.path.join(HERE, "mirrored.bin"), "wb") as f:
        f.write(blob.data)
    g.save_json(os.path.join(HERE, "mirrored.gltf"))
    write_obj("mirrored", flat, None, [[3 * k, 3 * k + 1, 3 * k + 2] for k in range(len(tri))])
    write_scenes("mirrored", "mirrored.gltf",
                 "translate = [0.5, 0.25, -0.5]\nscale = [-1.0, 1.0, 1.0]\n",
                 toml_material(*fac))


def skipped():
    """A GLB of one triangle primitive (u32 indices) beside what the reader skips: a
    points and a lines primitive, a morph target, a skin."""
    pos, nrm, tri = cube()
    g = GLTF2(asset=Asset(generator="pygltflib (machband tests/data/gltf/make.py)"))
    blob = Blob(g)
    p = blob.add(pos, FLOAT, "VEC3", 34962)
    n = blob.add(nrm, FLOAT, "VEC3", 34962)
    i = blob.add([x for t in tri for x in t], U32, "SCALAR", 34963)
    d = blob.add([[0.0, 0.1, 0.0]] * len(pos), FLOAT, "VEC3", 34962)
    g.meshes.append(Mesh(primitives=[
        Primitive(attributes=Attributes(POSITION=p, NORMAL=n), indices=i,
                  targets=[Attributes(POSITION=d)]),
        Primitive(attributes=Attributes(POSITION=p), mode=0),
        Primitive(attributes=Attributes(POSITION=p), mode=1),
    ], weights=[0.0]))
    g.nodes.append(Node(mesh=0, skin=0))
    g.nodes.append(Node())
    g.skins.append(Skin(joints=[1]))
    g.scenes.append(Scene(nodes=[0, 1]))
    g.scene = 0
    g.buffers.append(Buffer(byteLength=len(blob.data)))
    g.set_binary_blob(blob.data)
    g.save_binary(os.path.join(HERE, "skipped.glb"))


# The direct-render mapping (docs/scene-format.md, glTF files rendered directly), in the
# operation order of src/scene/gltf_scene.rs.

def sub(a, b):
    return [x - y for x, y in zip(a, b)]


def add(a, b):
    return [x + y for x, y in zip(a, b)]


def scale(a, k):
    return [x * k for x in a]


def length(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def normalize(a):
    n = length(a)
    return [x / n for x in a]


def cross(a, b):
    return [a[1] * b[2] - b[1] * a[2], a[2] * b[0] - b[2] * a[0], a[0] * b[1] - b[0] * a[1]]


def bounds(points):
    lo = [min(p[k] for p in points) for k in range(3)]
    hi = [max(p[k] for p in points) for k in range(3)]
    return scale(add(lo, hi), 0.5), length(sub(hi, lo)) * 0.5


RIG = [([1.0, 1.5, 1.0], 0.8, 0.8), ([-1.5, 0.25, 1.0], 0.3, 0.0)]


def rig(eye, target, up):
    back = normalize(sub(eye, target))
    right = normalize(cross(up, back))
    upv = cross(back, right)
    out = []
    for f, diffuse, specular in RIG:
        towards = add(add(scale(right, f[0]), scale(upv, f[1])), scale(back, f[2]))
        out.append("[[light]]\nposition = %s\ndiffuse = %s\nspecular = %s\n"
                   % (fmt(towards + [0.0]), fmt([diffuse] * 3), fmt([specular] * 3)))
    return "".join(out)


def framing(centre, radius):
    r = radius if radius > 0 else 1.0
    d = r / math.sin(math.radians(45.0 * 0.5))
    eye = add(centre, scale(normalize([1.0, 1.0, 2.0]), d))
    return eye, centre, [0.0, 1.0, 0.0], 45.0, (d - r) * 0.5, (d + r) * 2.0


def fmt(v):
    return "[%s]" % ", ".join(repr(float(x)) for x in v)


RANGE_LINEAR = 0.15


def light_toml(kind, at, axis_z, color, intensity, cone=None, rng=None):
    """A KHR light at node origin `at` with node +z axis `axis_z` (world); a `range` as
    the linear attenuation factor RANGE_LINEAR * range."""
    radiance = [f32(c) * f32(intensity) / math.pi for c in color]
    text = "[[light]]\ndiffuse = %s\nspecular = %s\n" % (fmt(radiance), fmt(radiance))
    if kind == "directional":
        return text + "position = %s\n" % fmt(axis_z + [0.0])
    linear = 0.0 if rng is None else RANGE_LINEAR * f32(rng)
    text += "position = %s\nattenuation = %s\n" % (fmt(at + [1.0]), fmt([0.0, linear, 1.0]))
    if kind == "spot":
        inner, outer = f32(cone[0]), f32(cone[1])
        ci, co = math.cos(inner), math.cos(outer)
        half = co + (ci - co) / math.sqrt(2.0)
        e = -math.log(2.0) / math.log(half)
        text += ("spot_direction = %s\nspot_exponent = %r\nspot_cutoff_deg = %r\n"
                 % (fmt([-x for x in axis_z]), min(e, 10000.0), min(math.degrees(outer), 90.0)))
    return text


def scene_toml(name, gltf_file, width, camera, lights):
    eye, target, up, proj, near, far = camera
    with open(os.path.join(HERE, name + "-scene.toml"), "w") as f:
        f.write("# written by make.py: the scene Scene::from_gltf makes of %s\n" % gltf_file)
        f.write("format = 1\n[output]\nwidth = %d\nheight = 1080\nencoding = \"srgb\"\n"
                "[render]\nshading = \"phong\"\nlocal_viewer = true\n" % width)
        f.write("[camera]\neye = %s\ntarget = %s\nup = %s\n%s\nnear = %r\nfar = %r\n"
                % (fmt(eye), fmt(target), fmt(up), proj, near, far))
        f.write(lights)
        f.write("[[mesh]]\ngltf = \"%s\"\n" % gltf_file)


def world_cube(t, s):
    """The cube's 24 vertices under translation t and scale s (exact here and in f64)."""
    return [[p[k] * f32(s[k]) + f32(t[k]) for k in range(3)] for p in cube()[0]]


def camera_lights():
    """A GLB: a floor and a box, a perspective camera (no zfar: the far plane from the
    bounds) under a parent node, behind an orthographic one in the camera array but
    after it in node order, and a point (with a range), a spot and a directional light,
    each placed by an exact matrix or TRS."""
    pos, nrm, tri = cube()
    g = GLTF2(asset=Asset(generator="pygltflib (machband tests/data/gltf/make.py)"),
              extensionsUsed=["KHR_lights_punctual"])
    blob = Blob(g)
    p = blob.add(pos, FLOAT, "VEC3", 34962)
    n = blob.add(nrm, FLOAT, "VEC3", 34962)
    i = blob.add([x for t in tri for x in t], U16, "SCALAR", 34963)
    floor = material(g, [0.6, 0.6, 0.6], 0.0, 0.8, [0.0, 0.0, 0.0])
    box = material(g, [0.75, 0.5, 0.25], 0.0, 0.4, [0.0, 0.0, 0.0])
    for m in (floor, box):
        g.meshes.append(Mesh(primitives=[Primitive(
            attributes=Attributes(POSITION=p, NORMAL=n), indices=i, material=m)]))
    g.cameras.append(Camera(type="orthographic", orthographic=Orthographic(
        xmag=3.0, ymag=2.0, znear=0.0, zfar=50.0)))
    g.cameras.append(Camera(type="perspective", perspective=Perspective(
        aspectRatio=1.5, yfov=0.8, znear=0.5)))
    lights = [
        {"type": "point", "color": [1.0, 0.9, 0.8], "intensity": 40.0, "range": 20.0},
        {"type": "spot", "color": [0.5, 0.75, 1.0], "intensity": 60.0,
         "spot": {"innerConeAngle": 0.25, "outerConeAngle": 0.5}},
        {"type": "directional", "color": [1.0, 1.0, 1.0], "intensity": 3.0},
    ]
    g.extensions = {"KHR_lights_punctual": {"lights": lights}}
    khr = lambda k: {"KHR_lights_punctual": {"light": k}}
    cam_z, cam_y = [0.0, 0.5, 1.0], [0.0, 1.0, -0.5]
    spot_z = [0.0, 1.0, 0.0]
    sun_x, sun_z = [1.0, 0.5, 0.0], [-0.5, 1.0, 0.25]
    sun_y = cross(sun_z, sun_x)
    mat = lambda x, y, z, t: x + [0.0] + y + [0.0] + z + [0.0] + t + [1.0]
    g.nodes = [
        Node(mesh=0, translation=[0.0, -0.55, 0.0], scale=[4.0, 0.1, 4.0]),
        Node(mesh=1),
        Node(translation=[0.0, 1.0, 0.0], children=[3]),
        Node(camera=1, matrix=mat([1.0, 0.0, 0.0], cam_y, cam_z, [0.0, 2.0, 5.0])),
        Node(translation=[2.0, 3.0, 2.0], extensions=khr(0)),
        Node(matrix=mat([1.0, 0.0, 0.0], [0.0, 0.0, -1.0], spot_z, [-1.5, 3.0, 1.0]),
             extensions=khr(1)),
        Node(matrix=mat(sun_x, sun_y, sun_z, [0.0, 0.0, 0.0]), extensions=khr(2)),
        Node(camera=0, translation=[0.0, 0.0, 10.0]),
    ]
    g.scenes.append(Scene(nodes=[0, 1, 2, 4, 5, 6, 7]))
    g.scene = 0
    g.buffers.append(Buffer(byteLength=len(blob.data)))
    g.set_binary_blob(blob.data)
    g.save_binary(os.path.join(HERE, "camera_lights.glb"))

    centre, radius = bounds(world_cube([0.0, -0.55, 0.0], [4.0, 0.1, 4.0])
                            + world_cube([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]))
    eye = [0.0, 3.0, 5.0]
    near = f32(0.5)
    far = max(2.0 * (length(sub(eye, centre)) + radius), 2.0 * near)
    camera = (eye, add(eye, normalize([-x for x in cam_z])), cam_y,
              "fovy_deg = %r" % math.degrees(f32(0.8)), near, far)
    text = (light_toml("point", [2.0, 3.0, 2.0], None, [1.0, 0.9, 0.8], 40.0, rng=20.0)
            + light_toml("spot", [-1.5, 3.0, 1.0], spot_z, [0.5, 0.75, 1.0], 60.0,
                         (0.25, 0.5))
            + light_toml("directional", None, sun_z, [1.0, 1.0, 1.0], 3.0))
    scene_toml("camera_lights", "camera_lights.glb", round(1080 * f32(1.5)), camera, text)


def ortho():
    """A GLB: a box and an orthographic camera turned 180 degrees about y (an exact
    quaternion), no lights: the default rig in the camera's axes."""
    pos, nrm, tri = cube()
    g = GLTF2(asset=Asset(generator="pygltflib (machband tests/data/gltf/make.py)"))
    blob = Blob(g)
    p = blob.add(pos, FLOAT, "VEC3", 34962)
    n = blob.add(nrm, FLOAT, "VEC3", 34962)
    i = blob.add([x for t in tri for x in t], U16, "SCALAR", 34963)
    m = material(g, [0.25, 0.5, 0.75], 0.5, 0.3, [0.0, 0.0, 0.0])
    g.meshes.append(Mesh(primitives=[Primitive(
        attributes=Attributes(POSITION=p, NORMAL=n), indices=i, material=m)]))
    g.cameras.append(Camera(type="orthographic", orthographic=Orthographic(
        xmag=1.6, ymag=1.2, znear=0.5, zfar=20.0)))
    g.nodes = [Node(mesh=0, scale=[1.5, 1.0, 1.0]),
               Node(camera=0, translation=[0.0, 0.25, -6.0], rotation=[0.0, 1.0, 0.0, 0.0])]
    g.scenes.append(Scene(nodes=[0, 1]))
    g.scene = 0
    g.buffers.append(Buffer(byteLength=len(blob.data)))
    g.set_binary_blob(blob.data)
    g.save_binary(os.path.join(HERE, "ortho.glb"))

    eye = [0.0, 0.25, -6.0]
    target, up = add(eye, [0.0, 0.0, 1.0]), [0.0, 1.0, 0.0]
    camera = (eye, target, up, "ortho_height = %r" % (2.0 * f32(1.2)), f32(0.5), f32(20.0))
    scene_toml("ortho", "ortho.glb", round(1080 * (f32(1.6) / f32(1.2))), camera,
               rig(eye, target, up))


def mirrored_framed():
    """mirrored.gltf has no camera and no light: the framing camera and the rig."""
    pos, _, tri = cube()
    placed = [[-pos[k][0] + 0.5, pos[k][1] + 0.25, pos[k][2] - 0.5] for t in tri for k in t]
    camera = framing(*bounds(placed))
    eye, target, up = camera[:3]
    camera = camera[:3] + ("fovy_deg = %r" % camera[3],) + camera[4:]
    scene_toml("mirrored", "mirrored.gltf", 1920, camera, rig(eye, target, up))


if __name__ == "__main__":
    cube_trs()
    mirrored()
    skipped()
    camera_lights()
    ortho()
    mirrored_framed()
