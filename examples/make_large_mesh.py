#!/usr/bin/env python3
"""Writes a GLB with a 1M+ triangle mesh for bench/trade (Python 3 standard library only,
deterministic): a finely tessellated displaced terrain (N x N quads, default N = 708: 1,002,528
triangles) on the floor of a closed 2 x 1.2 x 2 m box lit by a 0.5 x 0.5 m ceiling emitter
(radiance 10) and a point light (2 W/sr). Not committed: bench/trade makes it on demand.

Usage: python3 examples/make_large_mesh.py OUT.glb [N]
"""
import array
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from gltf_util import Document, Mesh, add_raw_mesh_node  # noqa: E402

SIZE, HEIGHT = 2.0, 1.2


def height(x, z):
    """Ridges and bumps, 0 .. ~0.25 m, smooth."""
    h = 0.06 * (math.sin(7.0 * x) * math.cos(5.0 * z) + 1.0)
    h += 0.03 * (math.sin(23.0 * x + 3.0 * z) + 1.0)
    h += 0.015 * (math.cos(61.0 * z - 11.0 * x) + 1.0)
    r = math.hypot(x - 1.3, z - 0.8)
    h += 0.12 * math.exp(-r * r / 0.05)
    return h


def main():
    out = sys.argv[1]
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 708
    step = SIZE / n
    positions, normals = array.array("f"), array.array("f")
    for j in range(n + 1):
        z = j * step
        for i in range(n + 1):
            x = i * step
            y = height(x, z)
            dx = (height(x + 1e-4, z) - height(x - 1e-4, z)) / 2e-4
            dz = (height(x, z + 1e-4) - height(x, z - 1e-4)) / 2e-4
            inv = 1.0 / math.sqrt(dx * dx + 1.0 + dz * dz)
            positions.extend((x, y, z))
            normals.extend((-dx * inv, inv, -dz * inv))
    indices = array.array("I")
    row = n + 1
    for j in range(n):
        for i in range(n):
            a = j * row + i
            # Counter-clockwise seen from above (+y).
            indices.extend((a, a + row, a + 1, a + 1, a + row, a + row + 1))

    doc = Document("pbgi examples/make_large_mesh.py")
    terrain_m = doc.material("terrain", (0.6, 0.55, 0.45))
    wall_m = doc.material("walls", (0.7, 0.7, 0.7))
    red_m = doc.material("red wall", (0.6, 0.1, 0.08))
    light_m = doc.material("ceiling light", (0.8, 0.8, 0.8), emission=(10.0, 10.0, 10.0))
    add_raw_mesh_node(doc, "terrain", positions, normals, indices, terrain_m)
    walls, red, light = Mesh(), Mesh(), Mesh()
    walls.add_box((0.0, -0.01, 0.0), (SIZE, HEIGHT, SIZE), outward=False)
    red.add_quad([(0.001, 0, 0), (0.001, HEIGHT, 0), (0.001, HEIGHT, SIZE), (0.001, 0, SIZE)],
                 (1, 0, 0))
    y = HEIGHT - 0.002
    light.add_quad([(0.75, y, 0.75), (1.25, y, 0.75), (1.25, y, 1.25), (0.75, y, 1.25)],
                   (0, -1, 0))
    doc.mesh_node("box", [(walls, wall_m), (red, red_m), (light, light_m)])
    doc.light("point", (1.6, 1.0, 0.4), (1.0, 0.85, 0.6), 2.0)
    doc.camera((1.0, 1.05, 0.02), (1.0, 0.1, 1.3), 65.0)
    doc.write_glb(out)
    print("wrote %s (%d triangles, %d bytes)" % (out, len(indices) // 3 + 14, os.path.getsize(out)))


if __name__ == "__main__":
    main()
