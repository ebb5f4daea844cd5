"""Ambient occlusion of a mesh whose depth and normals come from another renderer: trimesh's ray
caster (pure Python here; embree where installed) renders them, `ssrao.ao` shades them.

    python examples/trimesh_depth.py MESH [-o ao.png] [--width 320 --height 240] [--fov 40]

Needs `pip install trimesh rtree pillow` beside ssrao.
"""

import argparse
import math

import numpy as np
import trimesh
from PIL import Image

import ssrao


def render_depth_normals(mesh: trimesh.Trimesh, width: int, height: int, fov_deg: float):
    """Linear view depth (inf for background) and view-space normals of the mesh, from a camera on
    +z framing the sphere round its box, in ssrao's view conventions (x right, y up, looking down -z)."""
    low, high = mesh.bounds
    center, radius = (low + high) / 2, np.linalg.norm(high - low) / 2
    half = math.tan(math.radians(fov_deg) / 2)
    distance = radius / math.sin(math.radians(fov_deg) / 2)
    eye = center + np.array([0.0, 0.0, distance])
    ys, xs = np.mgrid[0:height, 0:width]
    # Pixel centres in normalised device coordinates, row 0 at the top.
    ndc_x = (2 * xs.ravel() + 1 - width) / width
    ndc_y = (height - 2 * ys.ravel() - 1) / height
    directions = np.stack([ndc_x * half * width / height, ndc_y * half, -np.ones(width * height)], axis=1)
    origins = np.tile(eye, (width * height, 1))
    hits, rays, faces = mesh.ray.intersects_location(origins, directions, multiple_hits=False)
    depth = np.full(width * height, np.inf, np.float32)
    normal = np.zeros((width * height, 3), np.float32)
    # The camera looks down -z from eye, so view depth is eye.z - hit.z.
    depth[rays] = eye[2] - hits[:, 2]
    normal[rays] = mesh.face_normals[faces]
    return depth.reshape(height, width), normal.reshape(height, width, 3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mesh")
    parser.add_argument("-o", "--output", default="ao.png")
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=240)
    parser.add_argument("--fov", type=float, default=40.0)
    parser.add_argument("--preset", default="default", choices=ssrao.presets())
    args = parser.parse_args()

    mesh = trimesh.load(args.mesh, force="mesh")
    depth, normal = render_depth_normals(mesh, args.width, args.height, args.fov)
    ao = ssrao.ao(depth, normal, fov=args.fov, preset=args.preset)
    Image.fromarray(np.round(ao * 255).astype(np.uint8), mode="L").save(args.output)
    covered = np.isfinite(depth)
    print(f"{args.output}: {args.width}x{args.height}, {covered.mean():.0%} covered, "
          f"mean AO {ao[covered].mean():.3f}")


if __name__ == "__main__":
    main()
