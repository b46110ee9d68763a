#!/usr/bin/env python3
"""Writes examples/cornell.gltf: the Cornell box (Cornell University Program of Computer Graphics
measurements, converted from mm to metres, y up) as a self-contained glTF 2.0 file with a base64
data-URI buffer. Python 3 standard library only.

The front (z = 0) is open; the camera sits at (0.278, 0.273, -0.800) looking down +z. Every face
is wound counter-clockwise seen from the box interior (the blocks' faces from outside the blocks),
so single-sided rendering works. The light is a 0.13 x 0.105 m quad 1 mm below the ceiling,
facing down, with radiance (17, 12, 4) = emissiveFactor (1, 12/17, 4/17) x
KHR_materials_emissive_strength 17 (glTF caps emissiveFactor at 1).

Usage: python3 examples/make_cornell.py [output.gltf]
"""
import base64
import json
import math
import os
import struct
import sys

# Cornell box data (mm).
FLOOR = [(552.8, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 559.2), (549.6, 0.0, 559.2)]
CEILING = [(556.0, 548.8, 0.0), (556.0, 548.8, 559.2), (0.0, 548.8, 559.2), (0.0, 548.8, 0.0)]
BACK = [(549.6, 0.0, 559.2), (0.0, 0.0, 559.2), (0.0, 548.8, 559.2), (556.0, 548.8, 559.2)]
RIGHT_GREEN = [(0.0, 0.0, 559.2), (0.0, 0.0, 0.0), (0.0, 548.8, 0.0), (0.0, 548.8, 559.2)]
LEFT_RED = [(552.8, 0.0, 0.0), (549.6, 0.0, 559.2), (556.0, 548.8, 559.2), (556.0, 548.8, 0.0)]
LIGHT_Y = 548.8 - 1.0
LIGHT = [(343.0, LIGHT_Y, 227.0), (343.0, LIGHT_Y, 332.0), (213.0, LIGHT_Y, 332.0),
         (213.0, LIGHT_Y, 227.0)]
SHORT_BLOCK = [
    [(130.0, 165.0, 65.0), (82.0, 165.0, 225.0), (240.0, 165.0, 272.0), (290.0, 165.0, 114.0)],
    [(290.0, 0.0, 114.0), (290.0, 165.0, 114.0), (240.0, 165.0, 272.0), (240.0, 0.0, 272.0)],
    [(130.0, 0.0, 65.0), (130.0, 165.0, 65.0), (290.0, 165.0, 114.0), (290.0, 0.0, 114.0)],
    [(82.0, 0.0, 225.0), (82.0, 165.0, 225.0), (130.0, 165.0, 65.0), (130.0, 0.0, 65.0)],
    [(240.0, 0.0, 272.0), (240.0, 165.0, 272.0), (82.0, 165.0, 225.0), (82.0, 0.0, 225.0)],
]
TALL_BLOCK = [
    [(423.0, 330.0, 247.0), (265.0, 330.0, 296.0), (314.0, 330.0, 456.0), (472.0, 330.0, 406.0)],
    [(423.0, 0.0, 247.0), (423.0, 330.0, 247.0), (472.0, 330.0, 406.0), (472.0, 0.0, 406.0)],
    [(472.0, 0.0, 406.0), (472.0, 330.0, 406.0), (314.0, 330.0, 456.0), (314.0, 0.0, 456.0)],
    [(314.0, 0.0, 456.0), (314.0, 330.0, 456.0), (265.0, 330.0, 296.0), (265.0, 0.0, 296.0)],
    [(265.0, 0.0, 296.0), (265.0, 330.0, 296.0), (423.0, 330.0, 247.0), (423.0, 0.0, 247.0)],
]
BOX_CENTRE = (278.0, 274.4, 279.6)

WHITE = (0.725, 0.71, 0.68)
RED = (0.63, 0.065, 0.05)
GREEN = (0.14, 0.45, 0.091)
LIGHT_RADIANCE = (17.0, 12.0, 4.0)
LIGHT_ALBEDO = (0.78, 0.78, 0.78)


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def normalize(a):
    n = math.sqrt(dot(a, a))
    return tuple(x / n for x in a)


def centroid(points):
    return tuple(sum(p[k] for p in points) / len(points) for k in range(3))


def oriented(quad, towards):
    """The quad wound so that its front faces `towards` (a direction)."""
    n = cross(sub(quad[1], quad[0]), sub(quad[2], quad[0]))
    return list(quad) if dot(n, towards) > 0 else list(reversed(quad))


class Primitive:
    def __init__(self):
        self.positions, self.normals, self.indices = [], [], []

    def add_quad(self, quad_mm):
        quad = [tuple(c / 1000.0 for c in p) for p in quad_mm]
        n = normalize(cross(sub(quad[1], quad[0]), sub(quad[2], quad[0])))
        base = len(self.positions)
        self.positions += quad
        self.normals += [n] * 4
        self.indices += [base, base + 1, base + 2, base, base + 2, base + 3]


def build_primitives():
    white, red, green, light = Primitive(), Primitive(), Primitive(), Primitive()
    for quad in (FLOOR, CEILING, BACK):
        white.add_quad(oriented(quad, sub(BOX_CENTRE, centroid(quad))))
    red.add_quad(oriented(LEFT_RED, sub(BOX_CENTRE, centroid(LEFT_RED))))
    green.add_quad(oriented(RIGHT_GREEN, sub(BOX_CENTRE, centroid(RIGHT_GREEN))))
    for block in (SHORT_BLOCK, TALL_BLOCK):
        middle = centroid([p for face in block for p in face])
        for face in block:
            white.add_quad(oriented(face, sub(centroid(face), middle)))
    light.add_quad(oriented(LIGHT, (0.0, -1.0, 0.0)))
    return [("white", WHITE, white), ("red", RED, red), ("green", GREEN, green),
            ("light", LIGHT_ALBEDO, light)]


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def main():
    out_path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "cornell.gltf")
    blob = bytearray()
    views, accessors, primitives, materials = [], [], [], []

    def add_view(data):
        while len(blob) % 4:
            blob.append(0)
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
        blob.extend(data)
        return len(views) - 1

    def add_vec3(values, with_bounds):
        view = add_view(b"".join(struct.pack("<3f", *v) for v in values))
        acc = {"bufferView": view, "componentType": 5126, "count": len(values), "type": "VEC3"}
        if with_bounds:
            acc["min"] = [min(f32(v[k]) for v in values) for k in range(3)]
            acc["max"] = [max(f32(v[k]) for v in values) for k in range(3)]
        accessors.append(acc)
        return len(accessors) - 1

    for index, (name, albedo, prim) in enumerate(build_primitives()):
        material = {
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorFactor": list(albedo) + [1.0],
                "metallicFactor": 0.0,
                "roughnessFactor": 1.0,
            },
        }
        if name == "light":
            strength = max(LIGHT_RADIANCE)
            material["emissiveFactor"] = [c / strength for c in LIGHT_RADIANCE]
            material["extensions"] = {
                "KHR_materials_emissive_strength": {"emissiveStrength": strength}}
        materials.append(material)
        position = add_vec3(prim.positions, True)
        normal = add_vec3(prim.normals, False)
        view = add_view(struct.pack("<%dH" % len(prim.indices), *prim.indices))
        accessors.append({"bufferView": view, "componentType": 5123,
                          "count": len(prim.indices), "type": "SCALAR"})
        primitives.append({"attributes": {"POSITION": position, "NORMAL": normal},
                           "indices": len(accessors) - 1, "material": index, "mode": 4})
    while len(blob) % 4:
        blob.append(0)

    doc = {
        "asset": {"version": "2.0", "generator": "pbgi examples/make_cornell.py"},
        "extensionsUsed": ["KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [{"name": "Cornell box", "nodes": [0, 1]}],
        "nodes": [
            {"name": "cornell box", "mesh": 0},
            # glTF cameras look down their local -Z; 180 degrees about Y turns that into +z.
            {"name": "camera", "camera": 0, "translation": [0.278, 0.273, -0.8],
             "rotation": [0.0, 1.0, 0.0, 0.0]},
        ],
        "cameras": [{
            "name": "camera",
            "type": "perspective",
            # 35 mm lens on a 25 x 25 mm film.
            "perspective": {"yfov": 2.0 * math.atan(0.0125 / 0.035), "aspectRatio": 1.0,
                            "znear": 0.01, "zfar": 100.0},
        }],
        "meshes": [{"name": "cornell box", "primitives": primitives}],
        "materials": materials,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{
            "byteLength": len(blob),
            "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode(),
        }],
    }
    with open(out_path, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print("wrote %s (%d triangles)" % (out_path,
                                       sum(len(p[2].indices) for p in build_primitives()) // 3))


if __name__ == "__main__":
    main()
