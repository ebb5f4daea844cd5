"""Screen-space ray-cast ambient occlusion (Varetto 2009) for NumPy depth and normals.

    import numpy as np, ssrao
    ao = ssrao.ao(depth, normal, fov=50.0)           # (H, W) float32, 1 = open
    ao = ssrao.ao(depth, focal_px=525.0, depth_scale=0.001, preset="high")
    scene = ssrao.load("protein.pdb")
    frame = scene.render(width=640, height=480, passes=("ao", "depth", "normal"))
    truth = ssrao.reference(scene, width=640, height=480)
    ssrao.compare(frame["ao"], truth)                # {'mae': ..., 'ssim': ...}

`ssrao.ao` runs on the CPU; `Scene.render` on a hardware GPU where there is one (wgpu), else
on the CPU; both in parallel with the GIL released. The conventions are those of
the command line's `ssrao ao` (see `help(ssrao.ao)`); the parameters those of `ssrao render
--help`, as attributes of `ssrao.AoParams`.
"""

from __future__ import annotations

import enum
from typing import Any, Optional

from ._ssrao import AoParams, LoadError, Scene, __version__, compare, load
from ._ssrao import ao as _ao
from ._ssrao import Scene as _Scene

__all__ = [
    "AoParams", "LoadError", "Preset", "Scene", "ao", "compare", "load", "presets", "reference", "__version__",
]

Preset = enum.Enum("Preset", {name.upper(): name for name in AoParams.presets()}, type=str)
Preset.__doc__ = """The presets by name (`Preset.HIGH == "high"`); `Preset.HIGH.params()` is its AoParams."""
Preset.params = lambda self: AoParams(self.value)

def presets() -> list:
    """The names of the presets, fastest first (`AoParams(preset)` builds one)."""
    return AoParams.presets()


def reference(scene: _Scene, **view: Any):
    """Ray-traced AO of a scene's view: `scene.reference(**view)` (see `help(ssrao.Scene.reference)`)."""
    return scene.reference(**view)


def _params(preset: str, params: Optional[AoParams], knobs: dict) -> AoParams:
    base = params if params is not None else AoParams(str(preset.value if isinstance(preset, Preset) else preset))
    return base.replace(**knobs) if knobs else base


def ao(
    depth: Any,
    normal: Any = None,
    *,
    fov: Optional[float] = None,
    focal_px: Optional[float] = None,
    ortho_half_height: Optional[float] = None,
    depth_kind: Optional[str] = None,
    near: Optional[float] = None,
    far: Optional[float] = None,
    depth_scale: Optional[float] = None,
    depth_denoise: int = 0,
    normal_encoding: Optional[str] = None,
    normal_space: str = "view",
    camera_to_world: Any = None,
    camera_convention: str = "opengl",
    flip_normal_y: bool = False,
    flip_normal_z: bool = False,
    preset: str = "default",
    params: Optional[AoParams] = None,
    blur_radius: Optional[int] = None,
    blur_depth_sigma: Optional[float] = None,
    **knobs: Any,
):
    """Ambient accessibility (1 = open, 0 = occluded) of a depth image, as `ssrao ao` computes it.

    depth: (H, W), or (N, H, W) for a batch (frames run in parallel); any real dtype and
        layout (float32 C-contiguous is read in place, anything else converted once). Values
        that are not finite or not positive, and linear depth of 1e9 and beyond (or beyond
        `far`), are background.
    normal: optional (H, W, 3) or (3, H, W) (with a leading N for a batch), unit vectors in
        the camera's space (x right, y up, z toward the viewer) unless normal_space="world".
        Without it, normals are reconstructed from depth. A normal facing away from the eye
        is turned toward it; one that is not a direction falls back to the depth's. Where most
        normals face away (normal_space, camera_convention or a flip mixed up), a UserWarning
        says so, as `ssrao ao` does.
    fov / focal_px / ortho_half_height: the projection of the camera that rendered the
        depth, exactly one: vertical field of view in degrees, vertical focal length in
        pixels (fy; the principal point at the image centre), or half the view height of an
        orthographic camera.
    depth_kind: "linear" (view depth, the default), "ray-distance" (distance from the eye
        along each pixel's ray), "normalized" (0 at near, 1 at far), "ndc" (a [0, 1]
        hardware depth buffer from near to far; far=float("inf") for an infinite far plane)
        or "reversed-ndc" (1 near, 0 far).
    near, far: clip planes, needed by "normalized", "ndc" and "reversed-ndc".
    depth_scale: world units per stored unit (a depth camera's millimetres: 0.001); 0 is no data.
    depth_denoise: edge-preserving smoothing radius in pixels (at most 32) for noisy depth.
    normal_encoding: "signed" (components in [-1, 1], the default) or "unsigned" (n * 0.5 + 0.5).
    normal_space: "view" or "world" (then camera_to_world, a 4x4, 3x4 or 3x3 camera-to-world
        matrix, is needed).
    camera_convention: which camera axes camera_to_world's columns are: "opengl" or "blender"
        (right, up, backward), "opencv" (right, down, forward: OpenCV, COLMAP, depth cameras)
        or "mitsuba" (left, up, forward: Mitsuba 3's to_world).
    flip_normal_y, flip_normal_z: negate a normal component (image-down or left-handed spaces).
    preset: "fast", "default", "high", ... (see ssrao.presets()); params: an AoParams instead;
        **knobs: any AoParams attribute on top (directions=16, radius_world=0.5, ...).
    blur_radius, blur_depth_sigma: the edge-aware blur (default: the estimator's own).

    Returns float32 (H, W) or (N, H, W). Raises ValueError naming the argument at fault.
    """
    return _ao(
        depth,
        normal,
        fov=fov,
        focal_px=focal_px,
        ortho_half_height=ortho_half_height,
        depth_kind=depth_kind,
        near=near,
        far=far,
        depth_scale=depth_scale,
        depth_denoise=depth_denoise,
        normal_encoding=normal_encoding,
        normal_space=normal_space,
        camera_to_world=camera_to_world,
        camera_convention=camera_convention,
        flip_normal_y=flip_normal_y,
        flip_normal_z=flip_normal_z,
        params=_params(preset, params, knobs),
        blur_radius=blur_radius,
        blur_depth_sigma=blur_depth_sigma,
    )


def _render(
    self: _Scene,
    *,
    eye: Any = None,
    target: Any = None,
    up: Any = None,
    fov: float = 45.0,
    ortho: bool = False,
    width: int = 1280,
    height: int = 720,
    passes: Any = ("ao", "shaded"),
    preset: str = "default",
    params: Optional[AoParams] = None,
    shading: str = "lambert",
    backend: str = "auto",
    outline: bool = False,
    **knobs: Any,
) -> dict:
    """Render the scene as `ssrao render` does.

    eye, target, up: three numbers each, in the file's coordinates (the scene's own view
        without them); fov: vertical, degrees; ortho: an orthographic view of the whole scene.
    passes: any of "ao" (H, W) ambient accessibility, "shaded" (H, W, 3) linear RGB on white,
        "depth" (H, W) linear view depth (inf for background), "normal" (H, W, 3) view-space
        normals facing the eye (0 for background).
    preset / params / **knobs: as for ssrao.ao.
    shading: "ao", "flat", "lambert", "sh" or "sh:PROBE", as `ssrao render --shading`.
    outline: depth-aware silhouette lines on the shaded pass, as `ssrao render --outline`.
    backend: "auto" (a hardware GPU where there is one, else the CPU), "gpu" (any adapter,
        software ones included; ValueError without one) or "cpu".

    Returns a dict of float32 arrays, one per pass.
    """
    return self._render(
        eye=eye,
        target=target,
        up=up,
        fov=fov,
        ortho=ortho,
        width=width,
        height=height,
        passes=list(passes),
        params=_params(preset, params, knobs),
        shading=shading,
        backend=backend,
        outline=outline,
    )


_Scene.render = _render


def _knob_doc() -> str:
    lines = [AoParams.__doc__ or "", "", "Parameters (the default preset's values):", ""]
    default = AoParams()
    for knob in AoParams.knobs():
        value = getattr(default, knob["name"])
        lines.append(f"{knob['name']} = {value!r}  ({knob['expected']})")
        lines.append(f"    {knob['summary']}")
    return "\n".join(lines)


try:
    AoParams.__doc__ = _knob_doc()
except (AttributeError, TypeError):  # an interpreter whose extension types keep their doc
    pass
