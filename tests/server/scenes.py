"""Small glTF 2.0 test scenes for the pbgid tests, built with the standard library only.

box_scene() is a closed-ish Cornell-style box (white floor, ceiling and back, red left, green
right wall, an emissive ceiling panel and a small block) with two cameras, about 30 triangles, so a
32x32 render with 3000 surfels takes well under a second.
"""
import base64
import json
import struct


def _quad(a, b, c, d):
    return [a, b, c, d]


def _box_quads():
    """(material, quad) pairs. Vertices counter-clockwise seen from inside the room."""
    quads = []
    # floor y=0 (normal +y), ceiling y=1 (normal -y), back z=0 (normal +z)
    quads.append((0, _quad((0, 0, 1), (1, 0, 1), (1, 0, 0), (0, 0, 0))))
    quads.append((0, _quad((0, 1, 0), (1, 1, 0), (1, 1, 1), (0, 1, 1))))
    quads.append((0, _quad((0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0))))
    # left x=0 red (normal +x), right x=1 green (normal -x)
    quads.append((1, _quad((0, 0, 1), (0, 0, 0), (0, 1, 0), (0, 1, 1))))
    quads.append((2, _quad((1, 0, 0), (1, 0, 1), (1, 1, 1), (1, 1, 0))))
    # emissive panel just under the ceiling, facing down
    quads.append((3, _quad((0.35, 0.995, 0.35), (0.65, 0.995, 0.35), (0.65, 0.995, 0.65),
                           (0.35, 0.995, 0.65))))
    # a block on the floor: four sides and a top
    x0, x1, z0, z1, h = 0.55, 0.8, 0.25, 0.5, 0.3
    quads.append((0, _quad((x0, h, z1), (x1, h, z1), (x1, h, z0), (x0, h, z0))))
    quads.append((0, _quad((x0, 0, z1), (x1, 0, z1), (x1, h, z1), (x0, h, z1))))
    quads.append((0, _quad((x1, 0, z0), (x0, 0, z0), (x0, h, z0), (x1, h, z0))))
    quads.append((0, _quad((x0, 0, z0), (x0, 0, z1), (x0, h, z1), (x0, h, z0))))
    quads.append((0, _quad((x1, 0, z1), (x1, 0, z0), (x1, h, z0), (x1, h, z1))))
    return quads


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _normalize(v):
    n = (v[0] ** 2 + v[1] ** 2 + v[2] ** 2) ** 0.5
    return (v[0] / n, v[1] / n, v[2] / n)


def box_document(emission=8.0):
    """Returns (gltf dict without buffer uri, binary buffer bytes)."""
    quads = _box_quads()
    prims = []
    binary = bytearray()
    views, accessors = [], []

    def add_view(data, target):
        while len(binary) % 4:
            binary.append(0)
        views.append({"buffer": 0, "byteOffset": len(binary), "byteLength": len(data),
                      "target": target})
        binary.extend(data)
        return len(views) - 1

    for material in range(4):
        pos, nrm, idx = [], [], []
        for m, q in quads:
            if m != material:
                continue
            n = _normalize(_cross(_sub(q[1], q[0]), _sub(q[2], q[0])))
            base = len(pos)
            pos.extend(q)
            nrm.extend([n] * 4)
            idx.extend([base, base + 1, base + 2, base, base + 2, base + 3])
        pdata = b"".join(struct.pack("<3f", *p) for p in pos)
        ndata = b"".join(struct.pack("<3f", *p) for p in nrm)
        idata = struct.pack("<%dI" % len(idx), *idx)
        pv, nv, iv = add_view(pdata, 34962), add_view(ndata, 34962), add_view(idata, 34963)
        lo = [min(p[i] for p in pos) for i in range(3)]
        hi = [max(p[i] for p in pos) for i in range(3)]
        accessors.append({"bufferView": pv, "componentType": 5126, "count": len(pos),
                          "type": "VEC3", "min": lo, "max": hi})
        accessors.append({"bufferView": nv, "componentType": 5126, "count": len(nrm),
                          "type": "VEC3"})
        accessors.append({"bufferView": iv, "componentType": 5125, "count": len(idx),
                          "type": "SCALAR"})
        a = len(accessors)
        prims.append({"attributes": {"POSITION": a - 3, "NORMAL": a - 2}, "indices": a - 1,
                      "material": material})

    doc = {
        "asset": {"version": "2.0", "generator": "pbgi tests/server/scenes.py"},
        "extensionsUsed": ["KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [
            {"mesh": 0},
            {"camera": 0, "translation": [0.5, 0.5, 2.3]},
            {"camera": 1, "translation": [0.3, 0.45, 2.0]},
        ],
        "cameras": [
            {"type": "perspective", "perspective": {"yfov": 0.6, "znear": 0.01}},
            {"type": "perspective", "perspective": {"yfov": 0.7, "znear": 0.01}},
        ],
        "meshes": [{"primitives": prims}],
        "materials": [
            {"pbrMetallicRoughness": {"baseColorFactor": [0.75, 0.75, 0.75, 1],
                                      "metallicFactor": 0}, "doubleSided": True},
            {"pbrMetallicRoughness": {"baseColorFactor": [0.7, 0.1, 0.1, 1],
                                      "metallicFactor": 0}, "doubleSided": True},
            {"pbrMetallicRoughness": {"baseColorFactor": [0.1, 0.7, 0.1, 1],
                                      "metallicFactor": 0}, "doubleSided": True},
            {"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1],
                                      "metallicFactor": 0},
             "emissiveFactor": [1, 1, 1],
             "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": emission}}},
        ],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(binary)}],
    }
    return doc, bytes(binary)


def to_gltf(doc, binary):
    """A .gltf (JSON) with the buffer as a data URI."""
    doc = json.loads(json.dumps(doc))
    doc["buffers"][0]["uri"] = ("data:application/octet-stream;base64," +
                                base64.b64encode(binary).decode())
    return json.dumps(doc).encode()


def to_glb(doc, binary):
    """A .glb: 12-byte header, JSON chunk, BIN chunk."""
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    binary = binary + b"\0" * (-len(binary) % 4)
    total = 12 + 8 + len(js) + 8 + len(binary)
    return (struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(js), b"JSON") + js +
            struct.pack("<I4s", len(binary), b"BIN\0") + binary)


def box_glb(emission=8.0):
    return to_glb(*box_document(emission))


def box_gltf(emission=8.0):
    return to_gltf(*box_document(emission))


def broken_accessor_glb():
    """A well-formed GLB whose POSITION accessor reads far past its bufferView (a 422)."""
    doc, binary = box_document()
    doc["accessors"][0]["count"] = 1 << 28
    return to_glb(doc, binary)
