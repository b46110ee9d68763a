#!/usr/bin/env python3
"""Writes the scenes of bench/pays_for_use.sh into OUTDIR (Python 3 standard library only):

- furnace_sphere.gltf: a closed 2 m box with an icosphere inside, every surface emissive (1) and
  albedo ALBEDO (default 0.5). Every point sees radiance 1 in every direction, so every surfel's
  radiance after bounce 1 is the same (1 + ALBEDO): radiance is uniform, curved clusters need no
  power SH.
- point_lit.gltf: the same box and sphere plus a block, not emissive, lit by one point light: no
  emitters at all.
- point_lit_tiny_emitter.gltf: the same plus a 2 cm emissive quad (2 triangles) under the ceiling.

Usage: python3 examples/make_pays_for_use.py OUTDIR [ALBEDO]
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from gltf_util import Document, Mesh  # noqa: E402

EYE, TARGET = (1.0, 1.0, 1.95), (1.0, 0.8, 0.0)


def room(doc, emission, albedo):
    walls, sphere = Mesh(), Mesh()
    walls.add_box((0.0, 0.0, 0.0), (2.0, 2.0, 2.0), outward=False)
    sphere.add_sphere((1.0, 0.6, 0.9), 0.5, 2)
    grey = doc.material("grey", (albedo,) * 3, emission=emission)
    return walls, sphere, grey


def main():
    out = sys.argv[1]
    albedo = float(sys.argv[2]) if len(sys.argv) > 2 else 0.5
    os.makedirs(out, exist_ok=True)

    doc = Document("pbgi examples/make_pays_for_use.py")
    walls, sphere, grey = room(doc, (1.0, 1.0, 1.0), albedo)
    doc.mesh_node("furnace", [(walls, grey), (sphere, grey)])
    doc.camera(EYE, TARGET, 70.0)
    doc.write_gltf(os.path.join(out, "furnace_sphere.gltf"))

    for tiny in (False, True):
        doc = Document("pbgi examples/make_pays_for_use.py")
        walls, sphere, grey = room(doc, None, 0.7)
        block = Mesh()
        block.add_box((0.2, 0.0, 0.3), (0.6, 0.7, 0.7))
        parts = [(walls, grey), (sphere, grey), (block, grey)]
        if tiny:
            quad = Mesh()
            y = 1.99
            quad.add_quad([(0.49, y, 0.49), (0.51, y, 0.49), (0.51, y, 0.51), (0.49, y, 0.51)],
                          (0.0, -1.0, 0.0))
            parts.append((quad, doc.material("tiny emitter", (0.8,) * 3, emission=(50.0,) * 3)))
        doc.mesh_node("room", parts)
        doc.light("point", (1.2, 1.7, 1.2), (1.0, 1.0, 1.0), 3.0)
        doc.camera(EYE, TARGET, 70.0)
        doc.write_gltf(os.path.join(out, "point_lit_tiny_emitter.gltf" if tiny else
                                    "point_lit.gltf"))
    print("wrote furnace_sphere.gltf, point_lit.gltf, point_lit_tiny_emitter.gltf in " + out)


if __name__ == "__main__":
    main()
