"""Type stubs of the ssrao package (the extension module `ssrao._ssrao` and its wrappers)."""

from enum import Enum
from os import PathLike
from typing import Any, Dict, List, Literal, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
Float32Array = npt.NDArray[np.float32]
Point = Tuple[float, float, float]
Pass = Literal["ao", "shaded", "depth", "normal"]

class LoadError(OSError):
    """A file could not be loaded: its message names the file (and the line, where there is one)."""

class AoParams:
    """AO parameters: a preset and any of its knobs changed; attributes are checked when set.
    Knobs not in effect read as None (the radius fraction under a world radius)."""

    estimator: Literal["seed", "horizon", "bitmask"]
    """The estimator: the note's (seed), the truth-matched horizon integral, or the truth-matched visibility bitmask."""
    resolution: Literal["full", "half"]
    """The AO at every pixel (full) or at half the width and height, upsampled by depth (half)."""
    thickness: float
    """Horizon integral: how far behind its visible surface an occluder is assumed to extend, in units of the world radius; 0 = visible surfaces only (thin structures such as fences want little)."""
    depth_ratio: float
    """Visibility bitmask: how deep an occluder reaches behind its visible surface, as a multiple of its extent along the march."""
    layout: Literal["even", "square"]
    """Direction layout of Eq. 1: evenly spaced angles, or the author's square perimeter."""
    directions: int
    """Number of directions N (square layout: the author's num_samples)."""
    rotate: bool
    """Rotate directions and offset the samples along them per pixel, 4x4 patterns (--no-rotate: off)."""
    steps: int
    """Most steps per ray S."""
    step_px: float
    """Base step in pixels, 0 = radius / steps."""
    step_growth: float
    """Step growth k in step(d) = step + k d^2, d in pixels."""
    radius_mode: Literal["object", "view"]
    """Radius mode: object (bounding sphere) or view (viewport diagonal)."""
    radius_fraction: Optional[float]
    """Radius fraction d_radius."""
    radius_world: Optional[float]
    """Absolute world radius R (overrides the radius mode)."""
    max_radius_px: float
    """Pixel radius clamp, in pixels of a frame --clamp-reference-height high."""
    clamp_reference_height: float
    """Frames taller than this scale --max-radius-px with their height, so 4K/8K images show the AO of the preview; 0 = absolute clamp."""
    falloff_target: float
    """Falloff target occ(d_max)/occ(0)."""
    term: Literal["direction", "occluder-normal"]
    """Occlusion term of Eq. 3: with the shaded point's normal, or with the occluder's."""
    min_cos_angle: float
    """Minimum cosine for a sample to count."""
    normalization: Literal["hits", "steps"]
    """Per-ray normalisation."""
    occlusion_factor: float
    """Occlusion factor."""
    mapping: Literal["smoothstep", "linear"]
    """Output mapping of occlusion to accessibility."""
    space: Literal["world", "screen"]
    """Space of O - P in Eq. 3."""
    normals: Literal["gbuffer", "depth"]
    """Normal source: the G-buffer's, or reconstructed from depth."""

    def __init__(self, preset: str = "default", **knobs: Any) -> None: ...
    @staticmethod
    def presets() -> List[str]:
        """The names of the presets, fastest first."""
    @staticmethod
    def knobs() -> List[Dict[str, Any]]:
        """Every knob: name, kind, expected, choices, optional, summary, doc."""
    def to_dict(self) -> Dict[str, Any]:
        """The knobs in effect, by name."""
    def replace(self, **knobs: Any) -> "AoParams":
        """A copy with knobs changed."""

class Scene:
    """A loaded scene (spheres, cylinders, meshes, volumes) in the file's units."""

    @property
    def name(self) -> str: ...
    @property
    def bounding_sphere(self) -> Optional[Tuple[Point, float]]:
        """Centre (file coordinates) and radius of the sphere the default view frames."""
    @property
    def warnings(self) -> List[str]: ...
    def render(
        self,
        *,
        eye: Optional[Point] = None,
        target: Optional[Point] = None,
        up: Optional[Point] = None,
        fov: float = 45.0,
        ortho: bool = False,
        width: int = 1280,
        height: int = 720,
        passes: Sequence[Pass] = ("ao", "shaded"),
        preset: str = "default",
        params: Optional[AoParams] = None,
        shading: str = "lambert",
        backend: Literal["auto", "gpu", "cpu"] = "auto",
        outline: bool = False,
        **knobs: Any,
    ) -> Dict[str, Float32Array]:
        """Render as `ssrao render` does: a dict of float32 arrays, one per pass."""
    def reference(
        self,
        *,
        eye: Optional[Point] = None,
        target: Optional[Point] = None,
        up: Optional[Point] = None,
        fov: float = 45.0,
        ortho: bool = False,
        width: int = 320,
        height: int = 180,
        radius: Optional[float] = None,
        samples: int = 256,
        seed: int = 1,
    ) -> Float32Array:
        """Ray-traced AO within the world radius (default a tenth of the bounding radius)."""

class Preset(str, Enum):
    """The presets by name; `Preset.HIGH.params()` is its AoParams."""

    FAST = "fast"
    SEED = "seed"
    HORIZON = "horizon"
    DEFAULT = "default"
    HIGH = "high"
    AUTHOR = "author"
    def params(self) -> AoParams: ...

def reference(scene: Scene, **view: Any) -> Float32Array:
    """Ray-traced AO of a scene's view: `scene.reference(**view)`."""

def presets() -> List[str]:
    """The names of the presets, fastest first."""

def ao(
    depth: ArrayLike,
    normal: Optional[ArrayLike] = None,
    *,
    fov: Optional[float] = None,
    focal_px: Optional[float] = None,
    ortho_half_height: Optional[float] = None,
    depth_kind: Optional[Literal["linear", "ray-distance", "normalized", "ndc", "reversed-ndc"]] = None,
    near: Optional[float] = None,
    far: Optional[float] = None,
    depth_scale: Optional[float] = None,
    depth_denoise: int = 0,
    normal_encoding: Optional[Literal["signed", "unsigned"]] = None,
    normal_space: Literal["view", "world"] = "view",
    camera_to_world: Optional[ArrayLike] = None,
    camera_convention: Literal["opengl", "blender", "opencv", "mitsuba"] = "opengl",
    flip_normal_y: bool = False,
    flip_normal_z: bool = False,
    preset: str = "default",
    params: Optional[AoParams] = None,
    blur_radius: Optional[int] = None,
    blur_depth_sigma: Optional[float] = None,
    **knobs: Any,
) -> Float32Array:
    """Ambient accessibility (1 = open) of a depth image (H, W) or batch (N, H, W)."""

def load(
    path: Union[str, "PathLike[str]"],
    *,
    water: bool = False,
    hydrogens: bool = True,
    color_by: str = "element",
    references_anywhere: bool = False,
) -> Scene:
    """A file in any format `ssrao render` reads, or a built-in scene by name."""

def compare(
    estimate: ArrayLike, reference: ArrayLike, mask: Optional[ArrayLike] = None
) -> Dict[str, float]:
    """MAE, RMSE, bias and SSIM over the mask's pixels (all without one), and their count."""
