#!/usr/bin/env python3
"""Writes examples/glossy.gltf: the Cornell box of make_cornell.py with glTF metallic-roughness
materials that are not Lambertian, as a self-contained glTF 2.0 file with a base64 data-URI
buffer. Python 3 standard library only.

Same geometry, camera and light as examples/cornell.gltf. The floor is a rough metal (metallic 1,
roughness 0.3, the white base), the tall block a glossy white dielectric (metallic 0, roughness
0.2), the short block gold (metallic 1, roughness 0.15); the walls, ceiling and light stay
diffuse (metallic 0, roughness 1: pure Lambert, see docs/materials.md).

Usage: python3 examples/make_glossy.py [output.gltf]
"""
import base64
import json
import math
import os
import struct
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import make_cornell as cornell  # noqa: E402

GOLD = (1.0, 0.766, 0.336)
# name, base colour, metallic, roughness.
MATERIALS = {
    "white": (cornell.WHITE, 0.0, 1.0),
    "red": (cornell.RED, 0.0, 1.0),
    "green": (cornell.GREEN, 0.0, 1.0),
    "light": (cornell.LIGHT_ALBEDO, 0.0, 1.0),
    "floor": (cornell.WHITE, 1.0, 0.3),
    "tall block": (cornell.WHITE, 0.0, 0.2),
    "short block": (GOLD, 1.0, 0.15),
}


def build_primitives():
    prims = {name: cornell.Primitive() for name in MATERIALS}
    centre = cornell.BOX_CENTRE
    for name, quad in (("floor", cornell.FLOOR), ("white", cornell.CEILING),
                       ("white", cornell.BACK), ("red", cornell.LEFT_RED),
                       ("green", cornell.RIGHT_GREEN)):
        prims[name].add_quad(cornell.oriented(quad, cornell.sub(centre, cornell.centroid(quad))))
    for name, block in (("short block", cornell.SHORT_BLOCK), ("tall block", cornell.TALL_BLOCK)):
        middle = cornell.centroid([p for face in block for p in face])
        for face in block:
            prims[name].add_quad(cornell.oriented(face, cornell.sub(cornell.centroid(face),
                                                                     middle)))
    prims["light"].add_quad(cornell.oriented(cornell.LIGHT, (0.0, -1.0, 0.0)))
    return [(name, prims[name]) for name in MATERIALS]


def main():
    out_path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "glossy.gltf")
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
            acc["min"] = [min(cornell.f32(v[k]) for v in values) for k in range(3)]
            acc["max"] = [max(cornell.f32(v[k]) for v in values) for k in range(3)]
        accessors.append(acc)
        return len(accessors) - 1

    prims = build_primitives()
    for index, (name, prim) in enumerate(prims):
        base, metallic, roughness = MATERIALS[name]
        material = {
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorFactor": list(base) + [1.0],
                "metallicFactor": metallic,
                "roughnessFactor": roughness,
            },
        }
        if name == "light":
            strength = max(cornell.LIGHT_RADIANCE)
            material["emissiveFactor"] = [c / strength for c in cornell.LIGHT_RADIANCE]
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
        "asset": {"version": "2.0", "generator": "pbgi examples/make_glossy.py"},
        "extensionsUsed": ["KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [{"name": "Glossy Cornell box", "nodes": [0, 1]}],
        "nodes": [
            {"name": "glossy cornell box", "mesh": 0},
            # glTF cameras look down their local -Z; 180 degrees about Y turns that into +z.
            {"name": "camera", "camera": 0, "translation": [0.278, 0.273, -0.8],
             "rotation": [0.0, 1.0, 0.0, 0.0]},
        ],
        "cameras": [{
            "name": "camera",
            "type": "perspective",
            "perspective": {"yfov": 2.0 * math.atan(0.0125 / 0.035), "aspectRatio": 1.0,
                            "znear": 0.01, "zfar": 100.0},
        }],
        "meshes": [{"name": "glossy cornell box", "primitives": primitives}],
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
    print("wrote %s (%d triangles)" % (out_path, sum(len(p.indices) for _, p in prims) // 3))


if __name__ == "__main__":
    main()
