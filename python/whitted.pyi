"""whitted: a Whitted-style ray tracer (reflection, refraction, shadows), from Python.

``Scene.load(path)``, ``Scene.from_toml(text)`` or ``Scene.from_dict(d)`` make a scene;
``scene.render()`` an ``Image`` whose ``array`` is a numpy float32 array (height, width, 3)
of linear RGB; ``scene.explain(x, y)`` the ray tree of a pixel as plain dicts.
"""

import os
from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

Vec3 = Tuple[float, float, float]
_Vec3Like = Union[Sequence[float], npt.ArrayLike]
_PathLike = Union[str, "os.PathLike[str]"]

class SceneError(Exception):
    """A scene that cannot be read or built.

    ``str(error)`` is the text ``whitted render`` prints after ``error:`` (with the
    offending line underlined where there is one).
    """

    file: str
    """The file (or ``<string>``, ``<dict>``) the problem is in."""
    line: Optional[int]
    """1-based line, or None where the problem has no place in the file."""
    column: Optional[int]
    """1-based column (in characters), or None."""
    message: str
    """What is wrong, without the location."""
    suggestion: Optional[str]
    """A hint such as "did you mean `radius`?", or None."""

class Camera:
    """The camera (a live view of the scene's ``[camera]`` table)."""

    position: Vec3
    """Where the eye is."""
    look_at: Vec3
    """The point the eye looks at."""
    up: Vec3
    """The direction that is up in the image."""
    fov: float
    """The vertical field of view in degrees, between 0 and 180."""

class Settings:
    """The render settings (a live view of the scene's ``[render]`` table)."""

    width: int
    """Image width in pixels."""
    height: int
    """Image height in pixels."""
    samples: Union[int, str]
    """Samples per pixel, or "adaptive"; setting a number turns adaptive sampling off."""
    max_depth: int
    """The deepest secondary ray; the primary ray is depth 0."""
    background: Vec3
    """The colour of rays that hit nothing (linear RGB)."""
    ambient: Vec3
    """The ambient light I_a (linear RGB)."""
    accel: str
    """The acceleration structure (bvh, bvh2, grid, octree, sphere-tree, spheres, none)."""
    seed: int
    """The seed of the per-pixel sample streams."""

class Material:
    """One material (a live view): Phong coefficients and the lecture's weights."""

    @property
    def name(self) -> Optional[str]:
        """The ``[materials.NAME]`` name, or None for an inline material."""
    @property
    def index(self) -> int:
        """Its index among the scene's materials (``explain``'s ``material``)."""
    color: Optional[Vec3]
    """The surface colour O of a plain material; None when a pattern colours it."""
    ambient: float
    """k_a (>= 0)."""
    diffuse: float
    """k_d (>= 0)."""
    specular: float
    """The Phong highlight coefficient (>= 0)."""
    shininess: float
    """The Phong exponent (>= 0)."""
    reflection: float
    """k_s, the weight of the reflected ray (0 to 1)."""
    transmission: float
    """k_t, the weight of the refracted ray (0 to 1)."""
    ior: float
    """The index of refraction inside the material (> 0)."""

class Materials(Mapping[str, Material]):
    """The named materials by name; an int index reaches any material."""

    def __getitem__(self, key: Union[str, int]) -> Material: ...
    def __contains__(self, name: object) -> bool: ...
    def __len__(self) -> int: ...
    def __iter__(self) -> Iterator[str]: ...
    def keys(self) -> List[str]:  # type: ignore[override]
        """The names, in file order."""
    def values(self) -> List[Material]:  # type: ignore[override]
        """The named materials, in file order."""
    def items(self) -> List[Tuple[str, Material]]:  # type: ignore[override]
        """(name, Material) pairs, in file order."""

class Object:
    """One object of the scene (a live view)."""

    @property
    def index(self) -> int:
        """Its index: shapes in file order, then meshes, then moving objects."""
    name: Optional[str]
    """Its name, or None."""
    @property
    def type(self) -> str:
        """sphere, plane, box, cylinder, cone, disk, triangle or mesh."""
    material: Union[str, int, None]
    """A named material's name, an unnamed one's index, or None (a mesh's own)."""
    transform: Optional[List[List[float]]]
    """World from object as 4 rows of 4 numbers, or None for the identity."""

class Objects(Sequence[Object]):
    """The objects, by int index or by name."""

    def __getitem__(self, key: Union[int, str]) -> Object: ...  # type: ignore[override]
    def __len__(self) -> int: ...
    def __contains__(self, name: object) -> bool: ...
    def __iter__(self) -> Iterator[Object]: ...

class Image:
    """A rendered image."""

    @property
    def width(self) -> int:
        """Width in pixels."""
    @property
    def height(self) -> int:
        """Height in pixels."""
    @property
    def array(self) -> npt.NDArray[np.float32]:
        """The pixels, shape (height, width, 3), linear RGB, row 0 at the top; the same
        array each time, and what ``save`` writes."""
    @property
    def stats(self) -> Dict[str, Union[int, float]]:
        """primary, shadow, reflected, refracted, total, primitive_tests, node_tests, seconds."""
    def save(self, path: _PathLike) -> None:
        """Writes .png, .ppm (8-bit sRGB) or .exr, .pfm (32-bit float, linear), atomically."""
    def _repr_png_(self) -> bytes:
        """PNG bytes (sRGB), for Jupyter."""

class Scene:
    """A scene: its camera, settings, materials and objects, to change and render."""

    @staticmethod
    def load(path: _PathLike) -> "Scene":
        """Reads a scene file (.toml) or a model (.obj, .ply, .gltf, .glb); raises SceneError."""
    @staticmethod
    def from_toml(text: str, path: Optional[_PathLike] = None) -> "Scene":
        """Parses scene text; ``path`` names it in messages and anchors relative paths."""
    @staticmethod
    def from_dict(d: Mapping[str, Any], path: Optional[_PathLike] = None) -> "Scene":
        """A scene from a dict with the TOML format's keys; raises SceneError."""
    def copy(self) -> "Scene":
        """An independent copy."""
    @property
    def path(self) -> str:
        """The file the scene came from (``<string>`` or ``<dict>`` otherwise)."""
    @property
    def camera(self) -> Camera:
        """The camera (a live view)."""
    @property
    def settings(self) -> Settings:
        """The render settings (a live view)."""
    @property
    def materials(self) -> Materials:
        """The named materials (live views)."""
    @property
    def objects(self) -> Objects:
        """The objects (live views)."""
    @property
    def light_count(self) -> int:
        """The number of lights."""
    def validate(self) -> None:
        """Builds the scene; raises SceneError if it cannot be built."""
    def render(
        self,
        *,
        width: Optional[int] = None,
        height: Optional[int] = None,
        samples: Optional[int] = None,
        max_depth: Optional[int] = None,
        threads: Optional[int] = None,
        progress: Optional[Callable[[int, int], Any]] = None,
        reference: bool = False,
    ) -> Image:
        """Renders the scene (the CLI's pixels, bit for bit: the SIMD wavefront, or with
        ``reference=True`` the scalar recursion that explain and aov trace), the GIL released;
        Ctrl-C raises KeyboardInterrupt; ``progress(pixels_done, pixels_total)`` is called while it runs."""
    def explain(
        self,
        x: int,
        y: int,
        *,
        width: Optional[int] = None,
        height: Optional[int] = None,
        max_depth: Optional[int] = None,
    ) -> Dict[str, Any]:
        """The ray tree of pixel (x, y) as dicts (the schema of docs/explain.md)."""
    def aov(
        self,
        name: str,
        *,
        width: Optional[int] = None,
        height: Optional[int] = None,
        samples: Optional[int] = None,
        max_depth: Optional[int] = None,
        threads: Optional[int] = None,
    ) -> npt.NDArray[np.float32]:
        """An AOV (depth, normal, albedo, object-id, material-id, tree-depth, tests,
        shadow-rays) as a float32 array (height, width, 3)."""
    def stats(self) -> Optional[Dict[str, Union[int, float]]]:
        """The ray counts of the last render, or None before the first."""

def default_scene_toml() -> str:
    """The built-in default scene's TOML text."""
