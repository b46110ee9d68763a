#!/usr/bin/env python3
"""Writes examples/interior.gltf: a textured interior for bench/trade (Python 3 standard library
only, deterministic). A 5 x 3 x 4 m room (y up) with a window-like emitter in the left wall (a
1.4 x 1.0 m sky-coloured panel, radiance (6, 7, 9)), a small warm ceiling panel, a spot light
(10 W/sr) aimed at a table of boxes, and five boxes. The floor (planks), the walls (plaster
blocks) and two boxes (checker) carry baseColorTexture PNGs embedded as data URIs, written with
zlib + struct. Every material is Lambertian: metallicFactor 0, roughnessFactor 1 (glTF's default
metallic is 1).

Usage: python3 examples/make_interior.py [output.gltf]
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from gltf_util import Document, Mesh, png_rgb  # noqa: E402

W, H, D = 5.0, 3.0, 4.0


def hash01(*k):
    """Deterministic pseudo-random in [0, 1) from integers."""
    h = 2166136261
    for v in k:
        h = ((h ^ (v & 0xFFFFFFFF)) * 16777619) & 0xFFFFFFFF
    h ^= h >> 13
    h = (h * 0x5BD1E995) & 0xFFFFFFFF
    h ^= h >> 15
    return h / 2.0**32


def planks(x, y):
    """128 x 128, four planks across, staggered joints, grain streaks."""
    plank = x // 32
    offset = int(hash01(plank, 1) * 128)
    joint = (y + offset) % 128 < 2 or x % 32 < 1
    tone = 0.75 + 0.25 * hash01(plank, (y + offset) // 128)
    grain = 0.9 + 0.1 * hash01(x, 7) * (1 if (y // 3 + x) % 5 else 0.5)
    if joint:
        return (60, 40, 25)
    return tuple(int(c * tone * grain) for c in (178, 128, 82))


def plaster(x, y):
    """64 x 64 pale blocks with mortar lines."""
    row = y // 16
    col = (x + (8 if row % 2 else 0)) // 32
    if y % 16 < 1 or (x + (8 if row % 2 else 0)) % 32 < 1:
        return (150, 146, 140)
    t = 0.93 + 0.07 * hash01(row, col, 3)
    return tuple(int(c * t) for c in (222, 214, 200))


def checker(x, y):
    return (200, 60, 50) if (x // 8 + y // 8) % 2 else (230, 220, 200)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "interior.gltf")
    doc = Document("pbgi examples/make_interior.py")
    floor_m = doc.material("floor planks", (1.0, 1.0, 1.0), texture_png=png_rgb(128, 128, planks))
    wall_m = doc.material("plaster wall", (1.0, 1.0, 1.0), texture_png=png_rgb(64, 64, plaster))
    ceil_m = doc.material("ceiling", (0.8, 0.8, 0.78))
    check_m = doc.material("checker box", (1.0, 1.0, 1.0), texture_png=png_rgb(64, 64, checker))
    blue_m = doc.material("blue box", (0.15, 0.25, 0.6))
    white_m = doc.material("white box", (0.7, 0.7, 0.7))
    window_m = doc.material("window", (0.0, 0.0, 0.0), emission=(6.0, 7.0, 9.0))
    lamp_m = doc.material("ceiling panel", (0.8, 0.8, 0.8), emission=(12.0, 10.0, 7.0))

    floor, walls, ceiling = Mesh(), Mesh(), Mesh()
    # Floor faces up, 1 texture repeat per metre; walls face into the room.
    floor.add_quad([(0, 0, 0), (W, 0, 0), (W, 0, D), (0, 0, D)], (0, 1, 0), (W, D))
    ceiling.add_quad([(0, H, 0), (W, H, 0), (W, H, D), (0, H, D)], (0, -1, 0))
    walls.add_quad([(0, 0, 0), (0, 0, D), (0, H, D), (0, H, 0)], (1, 0, 0), (D, H))
    walls.add_quad([(W, 0, 0), (W, 0, D), (W, H, D), (W, H, 0)], (-1, 0, 0), (D, H))
    walls.add_quad([(0, 0, 0), (W, 0, 0), (W, H, 0), (0, H, 0)], (0, 0, 1), (W, H))
    walls.add_quad([(0, 0, D), (W, 0, D), (W, H, D), (0, H, D)], (0, 0, -1), (W, H))

    window, lamp = Mesh(), Mesh()
    x = 0.002  # just inside the left wall
    window.add_quad([(x, 1.0, 1.2), (x, 2.0, 1.2), (x, 2.0, 2.6), (x, 1.0, 2.6)], (1, 0, 0))
    y = H - 0.002
    lamp.add_quad([(3.3, y, 2.6), (3.7, y, 2.6), (3.7, y, 3.0), (3.3, y, 3.0)], (0, -1, 0))

    checker_boxes, blue_boxes, white_boxes = Mesh(), Mesh(), Mesh()
    checker_boxes.add_box((1.2, 0.0, 2.2), (1.8, 0.6, 2.8), uv_per_metre=2.0)
    checker_boxes.add_box((3.6, 0.0, 1.0), (4.2, 0.4, 1.5), uv_per_metre=2.0)
    blue_boxes.add_box((2.4, 0.0, 2.8), (3.2, 1.1, 3.4))
    white_boxes.add_box((2.0, 0.7, 1.2), (3.0, 0.75, 2.0))  # a table top
    white_boxes.add_box((2.05, 0.0, 1.25), (2.15, 0.7, 1.35))
    white_boxes.add_box((2.85, 0.0, 1.25), (2.95, 0.7, 1.35))
    white_boxes.add_box((2.05, 0.0, 1.85), (2.15, 0.7, 1.95))
    white_boxes.add_box((2.85, 0.0, 1.85), (2.95, 0.7, 1.95))
    white_boxes.add_box((2.3, 0.75, 1.4), (2.6, 1.05, 1.7))  # a box on the table

    doc.mesh_node("room", [(floor, floor_m), (walls, wall_m), (ceiling, ceil_m),
                           (window, window_m), (lamp, lamp_m), (checker_boxes, check_m),
                           (blue_boxes, blue_m), (white_boxes, white_m)])
    doc.light("spot", (3.8, 2.7, 0.6), (1.0, 0.9, 0.75), 10.0, target=(2.5, 0.75, 1.6),
              inner_deg=15.0, outer_deg=25.0)
    doc.camera((4.6, 1.6, 0.3), (1.8, 0.7, 2.6), 60.0)
    doc.write_gltf(out)
    tris = sum(m.triangles() for m in (floor, walls, ceiling, window, lamp, checker_boxes,
                                        blue_boxes, white_boxes))
    print("wrote %s (%d triangles, %d bytes)" % (out, tris, os.path.getsize(out)))


if __name__ == "__main__":
    main()
