#!/usr/bin/env python3
"""Writes a heightfield as an ASCII PLY of doubles: hills 2 x 2 units across with 0.35 of relief,
120 x 120 vertices, placed at UTM-like coordinates (512000, 300, 4100000) as survey data is, so it
also exercises the loader's recentring. Used by BENCHMARKS.md ("Heightfields").

Usage: scripts/scenes/terrain.py OUTPUT.ply
"""
import math
import sys

SIDE = 120
OFFSET = (512000.0, 300.0, 4100000.0)


def main(path):
    vertices = []
    for j in range(SIDE):
        for i in range(SIDE):
            x = i / (SIDE - 1) * 2 - 1
            z = j / (SIDE - 1) * 2 - 1
            height = 0.25 * math.sin(x * 6) * math.cos(z * 5) + 0.1 * math.sin(x * 17 + z * 13)
            vertices.append((x + OFFSET[0], height + OFFSET[1], z + OFFSET[2]))
    quads = []
    for j in range(SIDE - 1):
        for i in range(SIDE - 1):
            v = j * SIDE + i
            quads.append((v, v + SIDE, v + SIDE + 1, v + 1))
    with open(path, "w") as out:
        out.write("ply\nformat ascii 1.0\n")
        out.write(f"element vertex {len(vertices)}\n")
        out.write("property double x\nproperty double y\nproperty double z\n")
        out.write(f"element face {len(quads)}\nproperty list uchar int vertex_indices\nend_header\n")
        for vertex in vertices:
            out.write("%.9f %.9f %.9f\n" % vertex)
        for quad in quads:
            out.write("4 %d %d %d %d\n" % quad)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
