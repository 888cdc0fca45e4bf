"""machband, a CPU rasterizer for lit triangle meshes, from Python.

Load or build a ``Scene``, render it with a ``Renderer`` into a numpy array, or prepare
it once (``Renderer.prepare``) and render many views of it, moving the camera, lights and
materials between renders. Cameras, lights and materials are dicts of the scene format's
keys (docs/scene-format.md: ``[camera]``, ``[[light]]``, ``[[material]]``), read by the
library's own parser: the same defaults and ranges, and errors naming the same keys.
"""

import os
from typing import Any, Callable, Literal, Optional, Sequence, TypedDict, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

class SceneError(ValueError):
    """A scene, mesh or value the library refuses: the library's message, naming the
    file, line and key or the index that is wrong."""

    key: Optional[str]
    """The scene key the library names (``light[1].attenuation``), where it names one."""

class CameraDict(TypedDict, total=False):
    """``[camera]``: each key optional when set (left out or None: kept)."""

    eye: Sequence[float]
    target: Sequence[float]
    up: Sequence[float]
    fov: Optional[float]
    """The vertical field of view in degrees (``fovy_deg`` in a file; either name)."""
    ortho_height: Optional[float]
    near: float
    far: float

class AreaDict(TypedDict, total=False):
    u: Sequence[float]
    v: Sequence[float]
    samples: Sequence[int]
    jitter: bool

class LightDict(TypedDict, total=False):
    """``[[light]]``: each key left out takes the format's default. position is
    (x, y, z, w): w = 1 a point light at xyz, w = 0 a directional one, xyz towards it;
    attenuation, spot_* and area only on a point light."""

    position: Sequence[float]
    ambient: Sequence[float]
    diffuse: Sequence[float]
    specular: Sequence[float]
    attenuation: Sequence[float]
    spot_direction: Sequence[float]
    spot_exponent: float
    spot_cutoff_deg: float
    area: AreaDict

class MaterialDict(TypedDict, total=False):
    """``[[material]]``: each key left out takes the format's default; a name left out
    keeps the material's (a new one: ``material{i}``)."""

    name: str
    ambient: Sequence[float]
    diffuse: Sequence[float]
    specular: Sequence[float]
    emission: Sequence[float]
    shininess: Union[float, Sequence[float]]
    specular_weight: Literal["constant", "schlick"]

class Scene:
    """A scene: camera, lights, materials, triangle meshes and the output settings.

    Made by ``Scene.load``, ``Scene.default``, ``Scene.from_mesh`` or
    ``Scene.from_trimesh``; ``width``, ``height`` and ``samples`` may be set before a
    render or a prepare (checked then: 1 to 32768 pixels, 1, 4, 8 or 16 samples per
    pixel). ``camera``, ``lights``, ``materials`` and ``ambient`` read and set the
    scene format's tables as dicts (a value the format refuses: SceneError naming the
    key, and nothing changes)."""

    width: int
    """Image width in pixels."""
    height: int
    """Image height in pixels."""
    samples: int
    """Samples per pixel: 1, 4, 8 or 16."""
    shading: Literal["flat", "gouraud", "phong"]
    """The shading mode (ValueError for another name)."""
    @property
    def camera(self) -> CameraDict:
        """The camera: eye, target, up, fov (None when orthographic), ortho_height (None
        when perspective), near, far. Set with a dict of any of those keys: each left
        out (or None) keeps its value; fov or ortho_height picks the projection."""
    @camera.setter
    def camera(self, camera: CameraDict) -> None: ...
    @property
    def lights(self) -> list[LightDict]:
        """The lights as ``[[light]]`` dicts. Set with a list of them (keys left out:
        the format's defaults)."""
    @lights.setter
    def lights(self, lights: Sequence[LightDict]) -> None: ...
    @property
    def materials(self) -> list[MaterialDict]:
        """The materials as ``[[material]]`` dicts, indexed as the meshes use them (0:
        the default material). Set with a list of them."""
    @materials.setter
    def materials(self, materials: Sequence[MaterialDict]) -> None: ...
    @property
    def ambient(self) -> list[float]:
        """The global ambient light (``[ambient] color``), linear RGB."""
    @ambient.setter
    def ambient(self, color: Sequence[float]) -> None: ...
    @property
    def triangles(self) -> int:
        """The number of triangles over all meshes."""
    @property
    def warnings(self) -> list[str]:
        """What loading repaired or skipped, one line per kind (naming the file and
        line)."""
    @staticmethod
    def load(path: Union[str, os.PathLike[str]], *, strict: bool = False) -> Scene:
        """Loads a TOML scene file, a glTF 2.0 file (.gltf, .glb) rendered directly, or
        a Wavefront OBJ file (.obj, with the materials of its MTL files; no textures)
        rendered directly as from_mesh sets a mesh up.

        A real file's small defects (a zero-length normal, a ``usemtl`` naming no
        defined material, a glTF feature skipped) are repaired, each kind one line in
        ``warnings``; with strict=True they raise SceneError instead, naming each.

        Raises SceneError naming the file, line and key that is wrong, OSError for a
        file that cannot be read."""
    @staticmethod
    def default() -> Scene:
        """The built-in default scene (a teapot and five spheres, 1280 x 720, 4
        samples)."""
    @staticmethod
    def from_mesh(
        vertices: npt.NDArray[Union[np.float32, np.float64]],
        faces: npt.NDArray[Union[np.int32, np.int64, np.uint32]],
        normals: Optional[npt.NDArray[Union[np.float32, np.float64]]] = None,
        *,
        camera: Optional[CameraDict] = None,
        lights: Optional[Sequence[LightDict]] = None,
        material: Optional[MaterialDict] = None,
        shading: Literal["flat", "gouraud", "phong"] = "phong",
        width: int = 1920,
        height: int = 1080,
        samples: int = 1,
    ) -> Scene:
        """One triangle mesh from numpy arrays, with a camera framing it and two
        directional lights (as a glTF file without camera or lights is rendered):
        Phong shading, sRGB, 1920 x 1080, 1 sample.

        vertices: float32/float64 (N, 3), finite. faces: int32/int64/uint32 (M, 3),
        indices in 0..N, counter-clockwise from the front. normals: None (averaged from
        the faces) or float32/float64 (N, 3), nonzero (normalised here).
        Keywords as the attributes set after: camera put over the framing camera,
        lights in place of the two (which follow a camera given), material for the
        mesh's (index 0). Raises ValueError naming the argument and index, TypeError
        for another dtype, SceneError naming a key the format refuses."""
    @staticmethod
    def from_trimesh(
        mesh: Any,
        *,
        camera: Optional[CameraDict] = None,
        lights: Optional[Sequence[LightDict]] = None,
        material: Optional[MaterialDict] = None,
        shading: Literal["flat", "gouraud", "phong"] = "phong",
        width: int = 1920,
        height: int = 1080,
        samples: int = 1,
    ) -> Scene:
        """A trimesh.Trimesh, or each mesh a trimesh.Scene's graph places (its world
        transform applied), as from_mesh of its arrays with the same keywords.

        Carried over: vertices, faces, the vertex normals trimesh already holds (else
        averaged here), one colour per mesh where simple (a textured visual's
        material main_color, or face or vertex colours all the same: RGB / 255 as the
        material's ambient and diffuse). Not: textures, UVs, colours varying over a
        mesh, alpha, the scene's camera and lights. ImportError without trimesh."""

class Prepared:
    """A scene prepared for many views (``Renderer.prepare``); ``set_camera``,
    ``set_lights`` and ``set_material`` change it between renders. Each render is the
    same bytes as the scene so changed, prepared afresh."""

    def set_camera(
        self,
        *,
        eye: Optional[Sequence[float]] = None,
        target: Optional[Sequence[float]] = None,
        up: Optional[Sequence[float]] = None,
        fov: Optional[float] = None,
        ortho_height: Optional[float] = None,
        near: Optional[float] = None,
        far: Optional[float] = None,
    ) -> None:
        """Moves the camera: eye, target, up (3 numbers each), fov the vertical field
        of view in degrees (perspective) or ortho_height (orthographic; the projection
        kind stays the scene's), near, far. Each left out keeps its value. Raises
        SceneError (and changes nothing) for a camera the renderer refuses."""
    @property
    def camera(self) -> CameraDict:
        """The camera the next render uses."""
    def set_lights(self, lights: Sequence[LightDict]) -> None:
        """Takes these ``[[light]]`` dicts in place of the lights (any number). Raises
        SceneError naming the key, and changes nothing, for one the renderer refuses."""
    def set_material(self, index: int, material: MaterialDict) -> None:
        """Takes this ``[[material]]`` dict for material ``index`` (the number of
        materials stays). Raises SceneError naming the key, and changes nothing, for
        one the renderer refuses or an index past the materials."""
    @property
    def lights(self) -> list[LightDict]:
        """The lights the next render uses."""
    @property
    def materials(self) -> list[MaterialDict]:
        """The materials the next render uses."""
    @property
    def width(self) -> int:
        """Image width in pixels."""
    @property
    def height(self) -> int:
        """Image height in pixels."""
    @property
    def samples(self) -> int:
        """Samples per pixel."""

class StageTimes(TypedDict):
    vertex: float
    setup_bin: float
    raster_shade: float
    frame: float

class Rendered(TypedDict, total=False):
    """What ``Renderer.render`` returns with depth, normals or ids: the colour and the
    AOVs asked for, all of the same render (the colour the same bytes as without them).
    With several samples a pixel's AOVs are the triangle's that covers most of its
    samples (the background counting as one candidate), at the pixel centre."""

    color: npt.NDArray[Any]
    """(H, W, 4): the array ``render`` returns without AOVs (``out`` where given)."""
    depth: npt.NDArray[np.float32]
    """(H, W): the eye-space distance along the view axis (for a perspective camera
    OpenGL's linearized depth, positive in front); +inf for the background."""
    normal: npt.NDArray[np.float32]
    """(H, W, 3): the world-space unit shading normal; 0, 0, 0 for the background."""
    mesh: npt.NDArray[np.int32]
    """(H, W): the mesh's index in the scene; -1 for the background (ids=True)."""
    triangle: npt.NDArray[np.int32]
    """(H, W): the triangle's index within its mesh; -1 for the background (ids=True).
    The ids are the library's uint32 with u32::MAX for the background, viewed as int32
    (the same memory, no copy), where those bits read -1."""

class Renderer:
    """The fast renderer, on ``threads`` worker threads of its own (0: one per core).

    The GIL is released while it renders. One renderer renders one frame at a time: a
    call from another thread while it renders raises RuntimeError. Ctrl-C stops a
    render (KeyboardInterrupt)."""

    def __init__(self, threads: int = 0) -> None: ...
    @property
    def threads(self) -> int:
        """The worker threads frames run on."""
    @property
    def stage_times(self) -> StageTimes:
        """The library's wall time of the last frame's stages in seconds (frame: their
        sum, without the call's own work)."""
    def prepare(self, scene: Scene) -> Prepared:
        """The scene (copied) prepared for many views. Raises SceneError for a scene
        the renderer refuses."""
    @overload
    def render(
        self,
        scene: Union[Scene, Prepared],
        linear: Literal[False] = False,
        out: Optional[npt.NDArray[np.uint8]] = None,
        *,
        progress: Optional[Callable[[float], object]] = None,
        depth: Literal[False] = False,
        normals: Literal[False] = False,
        ids: Literal[False] = False,
    ) -> npt.NDArray[np.uint8]:
        """Renders into an (H, W, 4) array, row 0 at the top: uint8 RGBA in the
        scene's encoding, or with linear=True float32 linear RGBA. With ``out``, into
        that C-contiguous writeable array of that shape and dtype, without a copy
        (ValueError naming what does not fit). Raises SceneError for a scene the
        renderer refuses, RuntimeError while another thread renders with it.

        progress: called with the fraction done (0.0 rising to 1.0, per row of tiles,
        one call at a time, from the render's threads); an exception from it stops the
        render and is raised here, as Ctrl-C's KeyboardInterrupt is.

        depth, normals, ids: with any true, the same render also gives those AOVs and
        returns a dict (``Rendered``) of the colour and them (see ``Rendered``)."""

    @overload
    def render(
        self,
        scene: Union[Scene, Prepared],
        linear: Literal[True],
        out: Optional[npt.NDArray[np.float32]] = None,
        *,
        progress: Optional[Callable[[float], object]] = None,
        depth: Literal[False] = False,
        normals: Literal[False] = False,
        ids: Literal[False] = False,
    ) -> npt.NDArray[np.float32]: ...
    @overload
    def render(
        self,
        scene: Union[Scene, Prepared],
        linear: bool = False,
        out: Optional[npt.NDArray[Any]] = None,
        *,
        progress: Optional[Callable[[float], object]] = None,
        depth: Literal[True],
        normals: bool = False,
        ids: bool = False,
    ) -> Rendered: ...
    @overload
    def render(
        self,
        scene: Union[Scene, Prepared],
        linear: bool = False,
        out: Optional[npt.NDArray[Any]] = None,
        *,
        progress: Optional[Callable[[float], object]] = None,
        depth: bool = False,
        normals: Literal[True],
        ids: bool = False,
    ) -> Rendered: ...
    @overload
    def render(
        self,
        scene: Union[Scene, Prepared],
        linear: bool = False,
        out: Optional[npt.NDArray[Any]] = None,
        *,
        progress: Optional[Callable[[float], object]] = None,
        depth: bool = False,
        normals: bool = False,
        ids: Literal[True],
    ) -> Rendered: ...
    @overload
    def render(
        self,
        scene: Union[Scene, Prepared],
        linear: bool = False,
        out: Optional[npt.NDArray[Any]] = None,
        *,
        progress: Optional[Callable[[float], object]] = None,
        depth: bool = False,
        normals: bool = False,
        ids: bool = False,
    ) -> Union[npt.NDArray[Any], Rendered]: ...
