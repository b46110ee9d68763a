#!/usr/bin/env python3
"""Writes the NDPBGI bench scenes as self-contained glTF 2.0 files (standard library only):

  glossy_panel.gltf   a 1 x 1 m metal panel (base 0.95/0.9/0.8, roughness 0.3) lit by a narrow
                      spot, tilted so that it throws the spot's light onto the diffuse back wall;
                      diffuse floor, back and side walls (white 0.7, red-ish side wall).
  cornell_glossy.gltf the Cornell box of examples/make_cornell.py with its floor a rough metal
                      (base = the white, metallic 1, roughness 0.4).

Camera 0 shows the whole scene; camera 1 only diffuse surfaces lit by the glossy one (so the
PBGI-vs-path-tracer error there measures the surfel side of NDPBGI alone).

Usage: python3 bench/make_nd_scenes.py OUT_DIR
"""
import base64
import json
import math
import os
import struct
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "examples"))
import make_cornell as mc  # noqa: E402


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def add(a, b):
    return tuple(x + y for x, y in zip(a, b))


def scale(a, s):
    return tuple(x * s for x in a)


def quad_around(centre, normal, side):
    """A square of `side` centred at `centre`, counter-clockwise seen from `normal`."""
    n = mc.normalize(normal)
    helper = (0.0, 1.0, 0.0) if abs(n[1]) < 0.9 else (1.0, 0.0, 0.0)
    t = mc.normalize(mc.cross(helper, n))
    b = mc.cross(n, t)
    h = side / 2.0
    return [add(centre, add(scale(t, sx * h), scale(b, sy * h)))
            for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]


class Doc:
    def __init__(self):
        self.blob = bytearray()
        self.views, self.accessors, self.primitives, self.materials = [], [], [], []

    def view(self, data):
        while len(self.blob) % 4:
            self.blob.append(0)
        self.views.append({"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(data)})
        self.blob.extend(data)
        return len(self.views) - 1

    def vec3(self, values, bounds):
        v = self.view(b"".join(struct.pack("<3f", *p) for p in values))
        acc = {"bufferView": v, "componentType": 5126, "count": len(values), "type": "VEC3"}
        if bounds:
            acc["min"] = [min(mc.f32(p[k]) for p in values) for k in range(3)]
            acc["max"] = [max(mc.f32(p[k]) for p in values) for k in range(3)]
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def primitive(self, material, quads):
        """Quads in metres, each counter-clockwise seen from its front."""
        positions, normals, indices = [], [], []
        for q in quads:
            n = mc.normalize(mc.cross(sub(q[1], q[0]), sub(q[2], q[0])))
            base = len(positions)
            positions += q
            normals += [n] * 4
            indices += [base, base + 1, base + 2, base, base + 2, base + 3]
        self.materials.append(material)
        pos = self.vec3(positions, True)
        nor = self.vec3(normals, False)
        v = self.view(struct.pack("<%dI" % len(indices), *indices))
        self.accessors.append({"bufferView": v, "componentType": 5125, "count": len(indices),
                               "type": "SCALAR"})
        self.primitives.append({"attributes": {"POSITION": pos, "NORMAL": nor},
                                "indices": len(self.accessors) - 1,
                                "material": len(self.materials) - 1, "mode": 4})

    def write(self, path, camera_node, yfov, lights=None, wall_camera=None):
        while len(self.blob) % 4:
            self.blob.append(0)
        nodes = [{"name": "geometry", "mesh": 0}, camera_node]
        cameras = [{"name": "camera", "type": "perspective",
                    "perspective": {"yfov": yfov, "aspectRatio": 1.0, "znear": 0.01,
                                    "zfar": 100.0}}]
        if wall_camera:
            node, fov = wall_camera
            nodes.append(dict(node, camera=1))
            cameras.append({"name": "diffuse view", "type": "perspective",
                            "perspective": {"yfov": fov, "aspectRatio": 1.0, "znear": 0.01,
                                            "zfar": 100.0}})
        doc = {
            "asset": {"version": "2.0", "generator": "pbgi bench/make_nd_scenes.py"},
            "extensionsUsed": ["KHR_materials_emissive_strength", "KHR_lights_punctual"],
            "scene": 0,
            "meshes": [{"name": "geometry", "primitives": self.primitives}],
            "materials": self.materials,
            "accessors": self.accessors,
            "bufferViews": self.views,
            "buffers": [{"byteLength": len(self.blob),
                         "uri": "data:application/octet-stream;base64," +
                                base64.b64encode(self.blob).decode()}],
            "cameras": cameras,
        }
        if lights:
            doc["extensions"] = {"KHR_lights_punctual": {"lights": [l for l, _ in lights]}}
            for i, (_, node) in enumerate(lights):
                node = dict(node)
                node["extensions"] = {"KHR_lights_punctual": {"light": i}}
                nodes.append(node)
        doc["nodes"] = nodes
        doc["scenes"] = [{"nodes": list(range(len(nodes)))}]
        with open(path, "w") as f:
            json.dump(doc, f, indent=1)
            f.write("\n")


def material(name, base, metallic=0.0, roughness=1.0):
    return {"name": name, "pbrMetallicRoughness": {"baseColorFactor": list(base) + [1.0],
                                                   "metallicFactor": metallic,
                                                   "roughnessFactor": roughness}}


def look_rotation(forward):
    """Quaternion turning the camera's -Z onto `forward` (y stays up)."""
    f = mc.normalize(forward)
    yaw = math.atan2(-f[0], -f[2])
    pitch = math.asin(f[1])
    cy, sy, cp, sp = math.cos(yaw / 2), math.sin(yaw / 2), math.cos(pitch / 2), math.sin(pitch / 2)
    # q = yaw about Y then pitch about X.
    return [cy * sp, sy * cp, -sy * sp, cy * cp]


def glossy_panel(path):
    d = Doc()
    s = 2.0
    floor = [(-s, 0.0, s), (s, 0.0, s), (s, 0.0, -s), (-s, 0.0, -s)]
    back = [(-s, 0.0, -s), (s, 0.0, -s), (s, 2.5, -s), (-s, 2.5, -s)]
    left = [(-s, 0.0, s), (-s, 0.0, -s), (-s, 2.5, -s), (-s, 2.5, s)]
    right = [(s, 0.0, -s), (s, 0.0, s), (s, 2.5, s), (s, 2.5, -s)]
    d.primitive(material("white", (0.7, 0.7, 0.7)), [floor, back])
    d.primitive(material("red", (0.7, 0.25, 0.2)), [left])
    d.primitive(material("green", (0.2, 0.6, 0.25)), [right])
    # The panel mirrors the spot onto the back wall at about (0, 1.4, -2).
    centre, light, target = (0.0, 0.45, 0.2), (1.2, 2.4, 1.6), (-0.3, 1.4, -s)
    normal = mc.normalize(add(mc.normalize(sub(light, centre)), mc.normalize(sub(target, centre))))
    d.primitive(material("metal", (0.95, 0.9, 0.8), metallic=1.0, roughness=0.3),
                [quad_around(centre, normal, 1.0)])
    to_panel = mc.normalize(sub(centre, light))
    spot = {"type": "spot", "color": [1.0, 0.95, 0.85], "intensity": 30.0,
            "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.3}}
    spot_node = {"translation": list(light), "rotation": look_rotation(to_panel)}
    eye = (0.0, 1.3, 3.9)
    cam = {"name": "camera", "camera": 0, "translation": list(eye),
           "rotation": look_rotation(sub((0.0, 0.9, -s), eye))}
    # The back wall only: neither the panel, the floor nor the open top in view.
    wall_eye = (0.0, 1.3, 1.5)
    wall = ({"name": "diffuse view", "translation": list(wall_eye),
             "rotation": look_rotation((0.0, 0.0, -1.0))}, 0.6)
    d.write(path, cam, 0.9, [(spot, spot_node)], wall)


def cornell_glossy(path):
    d = Doc()
    mm = lambda q: [tuple(c / 1000.0 for c in p) for p in q]  # noqa: E731
    for name, albedo, prim in mc.build_primitives():
        quads = [[prim.positions[i] for i in range(k, k + 4)]
                 for k in range(0, len(prim.positions), 4)]
        if name == "white":
            floor = mm(mc.oriented(mc.FLOOR, mc.sub(mc.BOX_CENTRE, mc.centroid(mc.FLOOR))))
            rest = [q for q in quads if not all(abs(p[1]) < 1e-9 for p in q)]
            d.primitive(material("white", albedo), rest)
            d.primitive(material("glossy floor", albedo, metallic=1.0, roughness=0.4), [floor])
            continue
        m = material(name, albedo)
        if name == "light":
            strength = max(mc.LIGHT_RADIANCE)
            m["emissiveFactor"] = [c / strength for c in mc.LIGHT_RADIANCE]
            m["extensions"] = {"KHR_materials_emissive_strength": {"emissiveStrength": strength}}
        d.primitive(m, quads)
    cam = {"name": "camera", "camera": 0, "translation": [0.278, 0.273, -0.8],
           "rotation": [0.0, 1.0, 0.0, 0.0]}
    # Low inside the box, tilted up at the back wall: the floor and the lamp out of view.
    wall = ({"name": "diffuse view", "translation": [0.278, 0.2, 0.02],
             "rotation": look_rotation((0.0, math.sin(0.2), math.cos(0.2)))}, 0.5)
    d.write(path, cam, 2.0 * math.atan(0.0125 / 0.035), None, wall)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    os.makedirs(out, exist_ok=True)
    glossy_panel(os.path.join(out, "glossy_panel.gltf"))
    cornell_glossy(os.path.join(out, "cornell_glossy.gltf"))
    print("wrote %s/glossy_panel.gltf and %s/cornell_glossy.gltf" % (out, out))


if __name__ == "__main__":
    main()
