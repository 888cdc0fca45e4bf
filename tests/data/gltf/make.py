#!/usr/bin/env python3
"""Writes the glTF test files of tests/gltf.rs with pygltflib (a tool no one here wrote),
and beside each the same geometry as an OBJ file and the two scene files that
tests/gltf.rs renders and compares: NAME.toml names the glTF, NAME-obj.toml the OBJ with
the node transform as translate/rotate_deg/scale and the glTF material as the scene
format's material (the mapping of docs/scene-format.md).

Run: pip install pygltflib==1.16.5 && python3 tests/data/gltf/make.py (from the repository
root; rewrites the files in tests/data/gltf/)."""

import math
import os
import struct

from pygltflib import (GLTF2, Accessor, Asset, Attributes, Buffer, BufferView, Material,
                       Mesh, Node, PbrMetallicRoughness, Primitive, Scene, Skin)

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


if __name__ == "__main__":
    cube_trs()
    mirrored()
    skipped()
