#!/usr/bin/env python3
"""Writes a (2, 3) torus knot as an OBJ tube of 400 rings x 16 facets, radius 0.35, without
normals (the loader smooths them) and wound inside out, as exported meshes sometimes are: a
smooth coarse mesh whose interpolated normals face away from the eye along every silhouette.
Used by BENCHMARKS.md ("Normals along silhouettes").

Usage: scripts/scenes/knot.py OUTPUT.obj
"""
import math
import sys

RINGS, FACETS, RADIUS = 400, 16, 0.35


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def unit(a):
    length = math.sqrt(sum(x * x for x in a))
    return tuple(x / length for x in a)


def centre(k):
    t = 2 * math.pi * k / RINGS
    return ((2 + math.cos(3 * t)) * math.cos(2 * t), (2 + math.cos(3 * t)) * math.sin(2 * t), -math.sin(3 * t))


def main(path):
    with open(path, "w") as out:
        for k in range(RINGS):
            p = centre(k)
            tangent = unit(sub(centre(k + 1), centre(k - 1)))
            across = cross(tangent, (0.0, 0.0, 1.0))
            if math.sqrt(sum(x * x for x in across)) < 1e-3:
                across = cross(tangent, (0.0, 1.0, 0.0))
            across = unit(across)
            other = cross(tangent, across)
            for j in range(FACETS):
                angle = 2 * math.pi * j / FACETS
                c, s = math.cos(angle), math.sin(angle)
                vertex = tuple(p[i] + RADIUS * (c * across[i] + s * other[i]) for i in range(3))
                out.write("v %.6f %.6f %.6f\n" % vertex)
        for k in range(RINGS):
            for j in range(FACETS):
                a0, a1 = k * FACETS + j, k * FACETS + (j + 1) % FACETS
                b0, b1 = (k + 1) % RINGS * FACETS + j, (k + 1) % RINGS * FACETS + (j + 1) % FACETS
                out.write("f %d %d %d %d\n" % (a0 + 1, b0 + 1, b1 + 1, a1 + 1))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
