#!/usr/bin/env python3
"""Writes a tree of 600 leaf cards: quads cut out by an alpha-masked texture of two leaves
(tree.obj, tree.mtl, leaf.png in the folder given), on an eight-sided trunk. Foliage as games
and architectural scenes draw it, for AO on cut-out surfaces. Used by BENCHMARKS.md ("Foliage").

    python3 scripts/scenes/tree.py OUT_DIR
"""
import math
import os
import random
import struct
import sys
import zlib


def png_rgba(path, width, height, pixel):
    rows = b"".join(b"\0" + b"".join(bytes(pixel(x, y)) for x in range(width)) for y in range(height))

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(rows, 9)))
        f.write(chunk(b"IEND", b""))


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    os.makedirs(out, exist_ok=True)
    rng = random.Random(7)
    size = 256

    def leaf(x, y):
        u, v = x / size, y / size
        leaves = ((0.3, 0.18, 0.42), (0.72, 0.2, 0.4))
        inside = any(((u - cx) / a) ** 2 + ((v - 0.5) / b) ** 2 < 1 for cx, a, b in leaves)
        return (60, 150, 40, 255 if inside else 0)

    png_rgba(os.path.join(out, "leaf.png"), size, size, leaf)
    with open(os.path.join(out, "tree.mtl"), "w") as f:
        f.write("newmtl leaf\nKd 0.3 0.6 0.2\nmap_Kd leaf.png\nnewmtl bark\nKd 0.4 0.3 0.2\n")

    def unit():
        while True:
            v = [rng.gauss(0, 1) for _ in range(3)]
            n = math.sqrt(sum(c * c for c in v))
            if n > 1e-6:
                return [c / n for c in v]

    vertices, uvs, cards = [], [], []
    for _ in range(600):
        d = unit()
        r = 1.6 * rng.uniform(0.3, 1) ** (1 / 3)
        centre = [d[0] * r, 3.2 + d[1] * r * 0.8, d[2] * r]
        u = unit()
        v = unit()
        dot = sum(a * b for a, b in zip(u, v))
        v = [b - a * dot for a, b in zip(u, v)]
        n = math.sqrt(sum(c * c for c in v))
        v = [c / n for c in v]
        base = len(vertices)
        for (a, b), st in zip(((-1, -1), (1, -1), (1, 1), (-1, 1)), ((0, 0), (1, 0), (1, 1), (0, 1))):
            vertices.append([centre[k] + 0.25 * (a * u[k] + b * v[k]) for k in range(3)])
            uvs.append(st)
        cards.append([base + 1, base + 2, base + 3, base + 4])
    with open(os.path.join(out, "tree.obj"), "w") as f:
        f.write("mtllib tree.mtl\n")
        for p in vertices:
            f.write("v %.5f %.5f %.5f\n" % tuple(p))
        for t in uvs:
            f.write("vt %.5f %.5f\n" % t)
        f.write("usemtl leaf\n")
        for q in cards:
            f.write("f " + " ".join("%d/%d" % (i, i) for i in q) + "\n")
        base = len(vertices)
        sides = 8
        for j in range(sides):
            a = 2 * math.pi * j / sides
            ring = (0.18 * math.cos(a), 0.18 * math.sin(a), 0.14 * math.cos(a), 0.14 * math.sin(a))
            f.write("v %.5f 0 %.5f\nv %.5f 3.0 %.5f\n" % ring)
        f.write("usemtl bark\n")
        for j in range(sides):
            a0 = base + 2 * j + 1
            a1 = base + 2 * ((j + 1) % sides) + 1
            f.write("f %d %d %d %d\n" % (a0, a1, a1 + 1, a0 + 1))


if __name__ == "__main__":
    main()
