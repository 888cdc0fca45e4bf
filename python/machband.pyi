"""machband, a CPU rasterizer for lit triangle meshes, from Python.

Load or build a ``Scene``, render it with a ``Renderer`` into a numpy array, or prepare
it once (``Renderer.prepare``) and render many views of it, moving the camera between
renders.
"""

import os
from typing import Literal, Optional, Sequence, TypedDict, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

class SceneError(ValueError):
    """A scene, mesh or value the library refuses: the library's message, naming the
    file, line and key or the index that is wrong."""

    key: Optional[str]
    """The scene key the library names (``light[1].attenuation``), where it names one."""

class Scene:
    """A scene: camera, lights, materials, triangle meshes and the output settings.

    Made by ``Scene.load``, ``Scene.default`` or ``Scene.from_mesh``; ``width``,
    ``height`` and ``samples`` may be set before a render or a prepare (checked then:
    1 to 32768 pixels, 1, 4, 8 or 16 samples per pixel)."""

    width: int
    """Image width in pixels."""
    height: int
    """Image height in pixels."""
    samples: int
    """Samples per pixel: 1, 4, 8 or 16."""
    shading: Literal["flat", "gouraud", "phong"]
    """The shading mode (ValueError for another name)."""
    @property
    def triangles(self) -> int:
        """The number of triangles over all meshes."""
    @staticmethod
    def load(path: Union[str, os.PathLike[str]]) -> Scene:
        """Loads a TOML scene file, or a glTF 2.0 file (.gltf, .glb) rendered directly.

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
    ) -> Scene:
        """One triangle mesh from numpy arrays, with a camera framing it and two
        directional lights (as a glTF file without camera or lights is rendered):
        Phong shading, sRGB, 1920 x 1080, 1 sample.

        vertices: float32/float64 (N, 3), finite. faces: int32/int64/uint32 (M, 3),
        indices in 0..N, counter-clockwise from the front. normals: None (averaged from
        the faces) or float32/float64 (N, 3), nonzero (normalised here).
        Raises ValueError naming the argument and index, TypeError for another dtype."""

class CameraDict(TypedDict):
    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float]
    fov: Optional[float]
    ortho_height: Optional[float]
    near: float
    far: float

class Prepared:
    """A scene prepared for many views (``Renderer.prepare``); ``set_camera`` moves the
    camera between renders. Each render is the same bytes as the scene with that camera
    prepared afresh."""

    def set_camera(
        self,
        *,
        eye: Optional[Sequence[float]] = None,
        target: Optional[Sequence[float]] = None,
        up: Optional[Sequence[float]] = None,
        fov: Optional[float] = None,
    ) -> None:
        """Moves the camera: eye, target, up (3 numbers each), fov the vertical field
        of view in degrees. Each left out keeps its value. Raises SceneError (and
        changes nothing) for a camera the renderer refuses."""
    @property
    def camera(self) -> CameraDict:
        """The camera the next render uses."""
    @property
    def width(self) -> int:
        """Image width in pixels."""
    @property
    def height(self) -> int:
        """Image height in pixels."""
    @property
    def samples(self) -> int:
        """Samples per pixel."""

class Renderer:
    """The fast renderer, on ``threads`` worker threads of its own (0: one per core).

    The GIL is released while it renders. One renderer renders one frame at a time: a
    call from another thread while it renders raises RuntimeError."""

    def __init__(self, threads: int = 0) -> None: ...
    @property
    def threads(self) -> int:
        """The worker threads frames run on."""
    def prepare(self, scene: Scene) -> Prepared:
        """The scene (copied) prepared for many views. Raises SceneError for a scene
        the renderer refuses."""
    @overload
    def render(
        self,
        scene: Union[Scene, Prepared],
        linear: Literal[False] = False,
        out: Optional[npt.NDArray[np.uint8]] = None,
    ) -> npt.NDArray[np.uint8]:
        """Renders into an (H, W, 4) array, row 0 at the top: uint8 RGBA in the
        scene's encoding, or with linear=True float32 linear RGBA. With ``out``, into
        that C-contiguous writeable array of that shape and dtype, without a copy
        (ValueError naming what does not fit). Raises SceneError for a scene the
        renderer refuses, RuntimeError while another thread renders with it."""

    @overload
    def render(
        self,
        scene: Union[Scene, Prepared],
        linear: Literal[True],
        out: Optional[npt.NDArray[np.float32]] = None,
    ) -> npt.NDArray[np.float32]: ...
