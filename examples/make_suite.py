#!/usr/bin/env python3
"""Writes the bench suite's own scenes into examples/ (Python 3 standard library only,
deterministic; bench/suite/run.sh renders them with pbgi and Blender Cycles). Every material is
Lambertian (metallicFactor 0, roughnessFactor 1), no textures, so the Cycles peer
(bench/cycles/cycles_render.py) renders them exactly.

  cornell_small.gltf  the Cornell box of make_cornell.py with a ceiling light of a quarter of the
                      area (0.065 x 0.0525 m, centred where the original is) and four times the
                      radiance (68, 48, 16): the same power, harder shadows, brighter light edges.
  bright_emitter.gltf a 4 cm emissive cube (radiance 2000) hanging in a grey 3 x 2.5 x 3 m room,
                      seen directly by the camera (about 2 pixels wide at 128x128): the scene that
                      punishes a renderer which quantises an emitter's coverage of a pixel.
  sun_room.gltf       a closed 4 x 2.5 x 4 m room lit only by a directional light (30 W/m^2,
                      irradiance on a perpendicular surface) through a 1.6 x 1.1 m window opening
                      in the left wall: a hard sun patch on the floor, the rest of the room lit
                      by its bounce.
  indirect.gltf       a 3 x 2.5 x 3 m room whose only emitter is a 0.6 x 0.6 m panel facing the
                      ceiling on top of a pedestal behind the camera: every surface below the panel
                      (most of the image) is lit indirectly, from the ceiling.
  caustic.gltf        a grey 3 x 2.5 x 3 m room; a narrow spot light (10 degrees, 300 W/sr) aimed
                      at a 0.8 x 0.8 m rough gold metal panel (metallic 1, roughness 0.2) on the
                      floor, whose reflection throws a caustic high on the back wall, and a dim
                      point light (3 W/sr) under the ceiling. The one suite scene that is not
                      Lambertian: light reaching diffuse walls through a metal surface (issue 12).

Usage: python3 examples/make_suite.py [output-folder]
"""
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import make_cornell as cornell  # noqa: E402
from gltf_util import Document, Mesh  # noqa: E402


def quad_normal(quad):
    n = cornell.cross(cornell.sub(quad[1], quad[0]), cornell.sub(quad[2], quad[0]))
    return cornell.normalize(n)


def cornell_small(path):
    """make_cornell.py's box, its light shrunk to half the width and depth, radiance x 4."""
    doc = Document("pbgi examples/make_suite.py")
    ly = cornell.LIGHT_Y
    cx, cz = (343.0 + 213.0) / 2, (227.0 + 332.0) / 2
    hx, hz = (343.0 - 213.0) / 4, (332.0 - 227.0) / 4
    light = [(cx + hx, ly, cz - hz), (cx + hx, ly, cz + hz), (cx - hx, ly, cz + hz),
             (cx - hx, ly, cz - hz)]
    radiance = tuple(4.0 * c for c in cornell.LIGHT_RADIANCE)
    parts = []
    meshes = {"white": Mesh(), "red": Mesh(), "green": Mesh(), "light": Mesh()}

    def add(mesh, quad_mm, towards):
        q = cornell.oriented(quad_mm, towards)
        mesh.add_quad([tuple(c / 1000.0 for c in p) for p in q], quad_normal(q))

    c = cornell.BOX_CENTRE
    for quad in (cornell.FLOOR, cornell.CEILING, cornell.BACK):
        add(meshes["white"], quad, cornell.sub(c, cornell.centroid(quad)))
    add(meshes["red"], cornell.LEFT_RED, cornell.sub(c, cornell.centroid(cornell.LEFT_RED)))
    add(meshes["green"], cornell.RIGHT_GREEN,
        cornell.sub(c, cornell.centroid(cornell.RIGHT_GREEN)))
    for block in (cornell.SHORT_BLOCK, cornell.TALL_BLOCK):
        middle = cornell.centroid([p for face in block for p in face])
        for face in block:
            add(meshes["white"], face, cornell.sub(cornell.centroid(face), middle))
    add(meshes["light"], light, (0.0, -1.0, 0.0))
    for m in meshes.values():
        m.uvs = []  # untextured
    mats = {"white": doc.material("white", cornell.WHITE),
            "red": doc.material("red", cornell.RED),
            "green": doc.material("green", cornell.GREEN),
            "light": doc.material("light", cornell.LIGHT_ALBEDO, emission=radiance)}
    parts = [(meshes[k], mats[k]) for k in ("white", "red", "green", "light")]
    doc.mesh_node("cornell box", parts)
    # make_cornell.py's camera: 35 mm lens on 25 mm film at (0.278, 0.273, -0.8) looking down +z.
    doc.camera((0.278, 0.273, -0.8), (0.278, 0.273, 0.0),
               math.degrees(2.0 * math.atan(0.0125 / 0.035)))
    doc.write_gltf(path)


def room(mesh, w, h, d):
    """An inward-facing box room [0, w] x [0, h] x [0, d]."""
    mesh.add_box((0.0, 0.0, 0.0), (w, h, d), outward=False)


def bright_emitter(path):
    doc = Document("pbgi examples/make_suite.py")
    grey = doc.material("grey wall", (0.6, 0.6, 0.6))
    floor_m = doc.material("floor", (0.5, 0.45, 0.4))
    blue = doc.material("blue box", (0.15, 0.25, 0.6))
    white = doc.material("white box", (0.75, 0.75, 0.75))
    lamp = doc.material("lamp", (0.8, 0.8, 0.8), emission=(2000.0, 1800.0, 1500.0))
    walls, floor, boxes_b, boxes_w, emitter = Mesh(), Mesh(), Mesh(), Mesh(), Mesh()
    w, h, d = 3.0, 2.5, 3.0
    full = Mesh()
    room(full, w, h, d)
    # split the room's floor (the third face, -y side seen from inside: +y normal) into its own
    # material; add_box writes 4 vertices and 6 indices per face
    for f in range(6):
        target = floor if f == 2 else walls
        base = len(target.positions)
        target.positions += full.positions[4 * f:4 * f + 4]
        target.normals += full.normals[4 * f:4 * f + 4]
        target.indices += [base + i - 4 * f for i in full.indices[6 * f:6 * f + 6]]
    boxes_b.add_box((0.5, 0.0, 1.8), (1.1, 0.8, 2.4))
    boxes_w.add_box((1.9, 0.0, 1.4), (2.4, 0.5, 1.9))
    s = 0.02
    cx, cy, cz = 1.55, 1.35, 1.9
    emitter.add_box((cx - s, cy - s, cz - s), (cx + s, cy + s, cz + s))
    for m in (walls, floor, boxes_b, boxes_w, emitter):
        m.uvs = []
    doc.mesh_node("room", [(walls, grey), (floor, floor_m), (boxes_b, blue), (boxes_w, white),
                           (emitter, lamp)])
    doc.camera((1.5, 1.2, 0.15), (1.5, 1.0, 3.0), 60.0)
    doc.write_gltf(path)


def sun_room(path):
    doc = Document("pbgi examples/make_suite.py")
    wall_m = doc.material("wall", (0.7, 0.68, 0.64))
    floor_m = doc.material("floor", (0.55, 0.42, 0.3))
    ceil_m = doc.material("ceiling", (0.8, 0.8, 0.8))
    box_m = doc.material("box", (0.3, 0.5, 0.35))
    w, h, d = 4.0, 2.5, 4.0
    walls, floor, ceiling, boxes = Mesh(), Mesh(), Mesh(), Mesh()
    floor.add_quad([(0, 0, 0), (w, 0, 0), (w, 0, d), (0, 0, d)], (0, 1, 0))
    ceiling.add_quad([(0, h, 0), (w, h, 0), (w, h, d), (0, h, d)], (0, -1, 0))
    walls.add_quad([(w, 0, 0), (w, 0, d), (w, h, d), (w, h, 0)], (-1, 0, 0))
    walls.add_quad([(0, 0, 0), (w, 0, 0), (w, h, 0), (0, h, 0)], (0, 0, 1))
    walls.add_quad([(0, 0, d), (w, 0, d), (w, h, d), (0, h, d)], (0, 0, -1))
    # the left wall (x = 0) around a window opening y in [y0, y1], z in [z0, z1]
    y0, y1, z0, z1 = 0.9, 2.0, 1.2, 2.8
    for (ya, yb, za, zb) in ((0, y0, 0, d), (y1, h, 0, d), (y0, y1, 0, z0), (y0, y1, z1, d)):
        walls.add_quad([(0, ya, za), (0, ya, zb), (0, yb, zb), (0, yb, za)], (1, 0, 0))
    boxes.add_box((1.3, 0.0, 1.7), (1.8, 0.45, 2.2))
    boxes.add_box((2.8, 0.0, 2.6), (3.4, 0.9, 3.3))
    for m in (walls, floor, ceiling, boxes):
        m.uvs = []
    doc.mesh_node("room", [(walls, wall_m), (floor, floor_m), (ceiling, ceil_m), (boxes, box_m)])
    # the sun travels along +x, down and a little along +z: a patch on the floor 1-2.5 m in
    sun = (1.0, -0.8, 0.3)
    doc.light("directional", (-1.0, 3.0, 1.5), (1.0, 0.95, 0.85), 30.0,
              target=tuple(p + q for p, q in zip((-1.0, 3.0, 1.5), sun)))
    doc.camera((3.7, 1.5, 0.3), (1.2, 0.6, 3.0), 65.0)
    doc.write_gltf(path)


def indirect(path):
    doc = Document("pbgi examples/make_suite.py")
    wall_m = doc.material("wall", (0.75, 0.75, 0.72))
    red = doc.material("red", (0.63, 0.065, 0.05))
    green = doc.material("green", (0.14, 0.45, 0.091))
    box_m = doc.material("box", (0.7, 0.7, 0.7))
    panel = doc.material("panel", (0.8, 0.8, 0.8), emission=(40.0, 36.0, 30.0))
    w, h, d = 3.0, 2.5, 3.0
    walls, left, right, boxes, emitter = Mesh(), Mesh(), Mesh(), Mesh(), Mesh()
    walls.add_quad([(0, 0, 0), (w, 0, 0), (w, 0, d), (0, 0, d)], (0, 1, 0))
    walls.add_quad([(0, h, 0), (w, h, 0), (w, h, d), (0, h, d)], (0, -1, 0))
    walls.add_quad([(0, 0, 0), (w, 0, 0), (w, h, 0), (0, h, 0)], (0, 0, 1))
    walls.add_quad([(0, 0, d), (w, 0, d), (w, h, d), (0, h, d)], (0, 0, -1))
    left.add_quad([(0, 0, 0), (0, 0, d), (0, h, d), (0, h, 0)], (1, 0, 0))
    right.add_quad([(w, 0, 0), (w, 0, d), (w, h, d), (w, h, 0)], (-1, 0, 0))
    # the pedestal, behind and right of the camera, its top the emitter facing the ceiling
    ph = 0.9
    boxes.add_box((2.1, 0.0, 0.1), (2.7, ph - 0.001, 0.7))
    emitter.add_quad([(2.1, ph, 0.1), (2.7, ph, 0.1), (2.7, ph, 0.7), (2.1, ph, 0.7)], (0, 1, 0))
    boxes.add_box((0.6, 0.0, 1.6), (1.2, 0.6, 2.2))
    boxes.add_box((1.6, 0.0, 2.0), (2.2, 1.2, 2.5))
    for m in (walls, left, right, boxes, emitter):
        m.uvs = []
    doc.mesh_node("room", [(walls, wall_m), (left, red), (right, green), (boxes, box_m),
                           (emitter, panel)])
    doc.camera((1.5, 0.8, 0.25), (1.4, 0.6, 3.0), 60.0)
    doc.write_gltf(path)


def caustic(path):
    doc = Document("pbgi examples/make_suite.py")
    wall_m = doc.material("wall", (0.7, 0.7, 0.7))
    floor_m = doc.material("floor", (0.5, 0.45, 0.4))
    # Metal, so not doc.material (Lambertian only): glTF metallic-roughness as written.
    doc.doc["materials"].append({"name": "gold panel", "pbrMetallicRoughness": {
        "baseColorFactor": [0.95, 0.8, 0.45, 1.0], "metallicFactor": 1.0,
        "roughnessFactor": 0.2}})
    panel_m = len(doc.doc["materials"]) - 1
    w, h, d = 3.0, 2.5, 3.0
    walls, floor, panel = Mesh(), Mesh(), Mesh()
    floor.add_quad([(0, 0, 0), (w, 0, 0), (w, 0, d), (0, 0, d)], (0, 1, 0))
    walls.add_quad([(0, h, 0), (w, h, 0), (w, h, d), (0, h, d)], (0, -1, 0))
    walls.add_quad([(0, 0, 0), (w, 0, 0), (w, h, 0), (0, h, 0)], (0, 0, 1))
    walls.add_quad([(0, 0, d), (w, 0, d), (w, h, d), (0, h, d)], (0, 0, -1))
    walls.add_quad([(0, 0, 0), (0, 0, d), (0, h, d), (0, h, 0)], (1, 0, 0))
    walls.add_quad([(w, 0, 0), (w, 0, d), (w, h, d), (w, h, 0)], (-1, 0, 0))
    py = 0.02  # just above the floor
    panel.add_quad([(1.1, py, 0.8), (1.9, py, 0.8), (1.9, py, 1.6), (1.1, py, 1.6)], (0, 1, 0))
    for m in (walls, floor, panel):
        m.uvs = []
    doc.mesh_node("room", [(walls, wall_m), (floor, floor_m), (panel, panel_m)])
    # The spot's mirror image through the panel lights the back wall (z = 3) near y = 1.8.
    doc.light("spot", (1.5, 1.0, 0.2), (1.0, 0.97, 0.9), 300.0, target=(1.5, py, 1.2),
              inner_deg=6.0, outer_deg=10.0)
    doc.light("point", (1.5, 2.4, 1.5), (1.0, 1.0, 1.0), 3.0)
    doc.camera((0.3, 1.2, 0.05), (1.7, 1.2, 3.0), 65.0)
    doc.write_gltf(path)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else HERE
    for name, make in (("cornell_small", cornell_small), ("bright_emitter", bright_emitter),
                       ("sun_room", sun_room), ("indirect", indirect), ("caustic", caustic)):
        path = os.path.join(out, name + ".gltf")
        make(path)
        print("wrote %s (%d bytes)" % (path, os.path.getsize(path)))


if __name__ == "__main__":
    main()
