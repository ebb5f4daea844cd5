#!/usr/bin/env python3
"""Writes a loose pile of 1500 grains (diameters 0.8-1.2, denser at the bottom, none
overlapping the 400 placed before it) in a 20 x 12 x 20 box as a LAMMPS dump with a diameter and
three types: a porous packing whose gaps show grains that hide others. Used by BENCHMARKS.md
("Particles").

Usage: scripts/scenes/pour.py OUTPUT.lammpstrj
"""
import math
import random
import sys


def main(path):
    rng = random.Random(5)
    grains = []
    tries = 0
    while len(grains) < 1500 and tries < 200000:
        tries += 1
        diameter = rng.uniform(0.8, 1.2)
        p = (rng.uniform(0, 20), rng.expovariate(1 / 3.0), rng.uniform(0, 20))
        if p[1] < diameter / 2 or p[1] > 12:
            continue
        if all(math.dist(p, q[:3]) >= (diameter + q[3]) / 2 for q in grains[-400:]):
            grains.append((*p, diameter))
    with open(path, "w") as out:
        out.write(f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{len(grains)}\n")
        out.write("ITEM: BOX BOUNDS pp ff pp\n0 20\n0 12\n0 20\nITEM: ATOMS id type x y z diameter\n")
        for i, (x, y, z, d) in enumerate(grains):
            out.write(f"{i + 1} {1 + i % 3} {x:.6f} {y:.6f} {z:.6f} {d:.6f}\n")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
