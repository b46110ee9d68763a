"""A small glTF 2.0 writer for the example scene generators (Python 3 standard library only):
meshes from flat position/normal/uv/index lists, Lambertian materials (metallicFactor 0 and
roughnessFactor 1 always written: glTF's default metallic is 1), emissive strength, PNG textures
embedded as data URIs, punctual lights, cameras; written as .gltf (base64 buffer) or .glb.
"""
import base64
import json
import math
import struct
import zlib


def png_rgb(width, height, pixel):
    """An 8-bit RGB PNG; pixel(x, y) returns (r, g, b) in 0..255."""
    rows = bytearray()
    for y in range(height):
        rows.append(0)  # filter: none
        for x in range(width):
            rows.extend(bytes(pixel(x, y)))

    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data +
                struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0,
                                                              0, 0)) +
            chunk(b"IDAT", zlib.compress(bytes(rows), 9)) + chunk(b"IEND", b""))


def look_at_rotation(eye, target):
    """Quaternion (x, y, z, w) turning a glTF camera (looking down -Z, +Y up) to look at target."""
    f = _normalize(tuple(t - e for t, e in zip(target, eye)))
    up = (0.0, 1.0, 0.0)
    r = _normalize(_cross(f, up))
    u = _cross(r, f)
    # Columns of the rotation matrix: r, u, -f.
    m = [[r[0], u[0], -f[0]], [r[1], u[1], -f[1]], [r[2], u[2], -f[2]]]
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        return ((m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s, 0.25 * s)
    if m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]) * 2
        return (0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s, (m[2][1] - m[1][2]) / s)
    if m[1][1] > m[2][2]:
        s = math.sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]) * 2
        return ((m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s, (m[0][2] - m[2][0]) / s)
    s = math.sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]) * 2
    return ((m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s, (m[1][0] - m[0][1]) / s)


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _normalize(a):
    n = math.sqrt(sum(x * x for x in a))
    return tuple(x / n for x in a)


def _f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


class Mesh:
    """Flat lists: positions/normals as (x, y, z) tuples, uvs as (u, v), triangle indices."""

    def __init__(self):
        self.positions, self.normals, self.uvs, self.indices = [], [], [], []

    def add_quad(self, corners, normal, uv_scale=(1.0, 1.0)):
        """A planar quad wound so its front faces `normal` (corners in order around it)."""
        # u runs along corners 0 -> 1 (uv_scale[0] repeats), v along 1 -> 2.
        su, sv = uv_scale
        uvs = [(0.0, 0.0), (su, 0.0), (su, sv), (0.0, sv)]
        a, b, c = corners[0], corners[1], corners[2]
        n = _cross(tuple(q - p for q, p in zip(b, a)), tuple(q - p for q, p in zip(c, a)))
        if sum(x * y for x, y in zip(n, normal)) < 0:
            corners, uvs = list(reversed(corners)), list(reversed(uvs))
        base = len(self.positions)
        self.positions += list(corners)
        self.normals += [tuple(normal)] * 4
        self.uvs += uvs
        self.indices += [base, base + 1, base + 2, base, base + 2, base + 3]

    def add_box(self, lo, hi, outward=True, uv_per_metre=None):
        """An axis-aligned box; faces outward (a block) or inward (a room)."""
        x0, y0, z0 = lo
        x1, y1, z1 = hi
        s = -1.0 if not outward else 1.0
        faces = [
            ([(x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0)], (-s, 0, 0), (z1 - z0, y1 - y0)),
            ([(x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)], (s, 0, 0), (z1 - z0, y1 - y0)),
            ([(x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)], (0, -s, 0), (x1 - x0, z1 - z0)),
            ([(x0, y1, z0), (x0, y1, z1), (x1, y1, z1), (x1, y1, z0)], (0, s, 0), (x1 - x0, z1 - z0)),
            ([(x0, y0, z0), (x0, y1, z0), (x1, y1, z0), (x1, y0, z0)], (0, 0, -s), (x1 - x0, y1 - y0)),
            ([(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)], (0, 0, s), (x1 - x0, y1 - y0)),
        ]
        for corners, n, size in faces:
            scale = (size[0] * uv_per_metre, size[1] * uv_per_metre) if uv_per_metre else (1, 1)
            self.add_quad(corners, n, scale)

    def add_sphere(self, centre, radius, subdivisions):
        """An icosphere, faces outward, smooth normals."""
        t = (1.0 + math.sqrt(5.0)) / 2.0
        verts = [_normalize(v) for v in [
            (-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t),
            (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]]
        faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
                 (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
                 (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
        for _ in range(subdivisions):
            cache, new_faces = {}, []

            def mid(i, j):
                key = (min(i, j), max(i, j))
                if key not in cache:
                    a, b = verts[i], verts[j]
                    verts.append(_normalize(tuple((p + q) / 2 for p, q in zip(a, b))))
                    cache[key] = len(verts) - 1
                return cache[key]

            for a, b, c in faces:
                ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
                new_faces += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
            faces = new_faces
        base = len(self.positions)
        for v in verts:
            self.positions.append(tuple(c + radius * x for c, x in zip(centre, v)))
            self.normals.append(v)
            self.uvs.append((0.5 + math.atan2(v[2], v[0]) / (2 * math.pi), 0.5 - math.asin(v[1]) / math.pi))
        for a, b, c in faces:
            self.indices += [base + a, base + b, base + c]

    def triangles(self):
        return len(self.indices) // 3


class Document:
    def __init__(self, generator):
        self.blob = bytearray()
        self.doc = {"asset": {"version": "2.0", "generator": generator}, "scene": 0,
                    "scenes": [{"nodes": []}], "nodes": [], "meshes": [], "materials": [],
                    "accessors": [], "bufferViews": []}
        self.extensions = set()

    def _view(self, data, target=None):
        while len(self.blob) % 4:
            self.blob.append(0)
        v = {"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(data)}
        if target:
            v["target"] = target
        self.doc["bufferViews"].append(v)
        self.blob.extend(data)
        return len(self.doc["bufferViews"]) - 1

    def _accessor(self, values, kind, fmt, bounds=False, target=34962):
        comps = {"VEC3": 3, "VEC2": 2}[kind]
        data = struct.pack("<%d%s" % (len(values) * comps, fmt), *[c for v in values for c in v])
        acc = {"bufferView": self._view(data, target), "componentType": 5126,
               "count": len(values), "type": kind}
        if bounds:
            acc["min"] = [min(_f32(v[k]) for v in values) for k in range(comps)]
            acc["max"] = [max(_f32(v[k]) for v in values) for k in range(comps)]
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def material(self, name, albedo, emission=None, texture_png=None, double_sided=False):
        """Lambertian; emission = (r, g, b) radiance; texture_png = PNG bytes (base colour)."""
        m = {"name": name, "pbrMetallicRoughness": {"baseColorFactor": list(albedo) + [1.0],
                                                     "metallicFactor": 0.0,
                                                     "roughnessFactor": 1.0}}
        if emission:
            strength = max(emission)
            m["emissiveFactor"] = [c / strength for c in emission]
            if strength != 1.0:
                m["extensions"] = {"KHR_materials_emissive_strength": {"emissiveStrength": strength}}
                self.extensions.add("KHR_materials_emissive_strength")
        if texture_png:
            self.doc.setdefault("images", []).append(
                {"uri": "data:image/png;base64," + base64.b64encode(texture_png).decode()})
            self.doc.setdefault("samplers", []).append(
                {"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497})
            self.doc.setdefault("textures", []).append(
                {"source": len(self.doc["images"]) - 1, "sampler": len(self.doc["samplers"]) - 1})
            m["pbrMetallicRoughness"]["baseColorTexture"] = {"index": len(self.doc["textures"]) - 1}
        if double_sided:
            m["doubleSided"] = True
        self.doc["materials"].append(m)
        return len(self.doc["materials"]) - 1

    def mesh_node(self, name, parts):
        """parts: [(Mesh, material index)]; one mesh with a primitive per part, one node."""
        prims = []
        for mesh, mat in parts:
            attrs = {"POSITION": self._accessor(mesh.positions, "VEC3", "f", True),
                     "NORMAL": self._accessor(mesh.normals, "VEC3", "f")}
            if mesh.uvs:
                attrs["TEXCOORD_0"] = self._accessor(mesh.uvs, "VEC2", "f")
            big = len(mesh.positions) > 65535
            data = struct.pack("<%d%s" % (len(mesh.indices), "I" if big else "H"), *mesh.indices)
            self.doc["accessors"].append({"bufferView": self._view(data, 34963),
                                          "componentType": 5125 if big else 5123,
                                          "count": len(mesh.indices), "type": "SCALAR"})
            prims.append({"attributes": attrs, "indices": len(self.doc["accessors"]) - 1,
                          "material": mat, "mode": 4})
        self.doc["meshes"].append({"name": name, "primitives": prims})
        self._node({"name": name, "mesh": len(self.doc["meshes"]) - 1})

    def camera(self, eye, target, yfov_deg, aspect=1.0):
        self.doc.setdefault("cameras", []).append({"type": "perspective", "perspective": {
            "yfov": math.radians(yfov_deg), "aspectRatio": aspect, "znear": 0.01, "zfar": 1000.0}})
        self._node({"name": "camera", "camera": len(self.doc["cameras"]) - 1,
                    "translation": list(eye), "rotation": list(look_at_rotation(eye, target))})

    def light(self, kind, position, colour, intensity, target=None, inner_deg=None,
              outer_deg=None):
        """KHR_lights_punctual point or spot (W/sr in this renderer's units), or directional
        (irradiance W/m^2 on a perpendicular surface, travelling from position to target)."""
        self.extensions.add("KHR_lights_punctual")
        lights = self.doc.setdefault("extensions", {}).setdefault(
            "KHR_lights_punctual", {"lights": []})["lights"]
        light = {"type": kind, "color": list(colour), "intensity": intensity}
        node = {"name": kind + " light", "translation": list(position)}
        if kind == "spot":
            light["spot"] = {"innerConeAngle": math.radians(inner_deg),
                             "outerConeAngle": math.radians(outer_deg)}
            node["rotation"] = list(look_at_rotation(position, target))
        elif kind == "directional":
            node["rotation"] = list(look_at_rotation(position, target))
        lights.append(light)
        node["extensions"] = {"KHR_lights_punctual": {"light": len(lights) - 1}}
        self._node(node)

    def _node(self, node):
        self.doc["nodes"].append(node)
        self.doc["scenes"][0]["nodes"].append(len(self.doc["nodes"]) - 1)

    def _finish(self):
        while len(self.blob) % 4:
            self.blob.append(0)
        if self.extensions:
            self.doc["extensionsUsed"] = sorted(self.extensions)
        return self.doc

    def write_gltf(self, path):
        doc = self._finish()
        doc["buffers"] = [{"byteLength": len(self.blob), "uri": "data:application/octet-stream;"
                           "base64," + base64.b64encode(self.blob).decode()}]
        with open(path, "w") as f:
            json.dump(doc, f, separators=(",", ":"))
            f.write("\n")

    def write_glb(self, path):
        doc = self._finish()
        doc["buffers"] = [{"byteLength": len(self.blob)}]
        js = json.dumps(doc, separators=(",", ":")).encode()
        js += b" " * ((4 - len(js) % 4) % 4)
        total = 12 + 8 + len(js) + 8 + len(self.blob)
        with open(path, "wb") as f:
            f.write(struct.pack("<4sII", b"glTF", 2, total))
            f.write(struct.pack("<I4s", len(js), b"JSON") + js)
            f.write(struct.pack("<I4s", len(self.blob), b"BIN\x00"))
            f.write(self.blob)


def add_raw_mesh_node(doc, name, positions, normals, indices, material):
    """One primitive from flat array('f') positions/normals and array('I') indices (large meshes
    without per-vertex tuples)."""
    import array
    assert positions.typecode == "f" and normals.typecode == "f" and indices.typecode == "I"
    count = len(positions) // 3
    lo = [min(positions[k::3]) for k in range(3)]
    hi = [max(positions[k::3]) for k in range(3)]
    attrs = {}
    for key, data, bounds in (("POSITION", positions, True), ("NORMAL", normals, False)):
        acc = {"bufferView": doc._view(data.tobytes(), 34962), "componentType": 5126,
               "count": count, "type": "VEC3"}
        if bounds:
            acc["min"], acc["max"] = lo, hi
        doc.doc["accessors"].append(acc)
        attrs[key] = len(doc.doc["accessors"]) - 1
    assert array.array("I").itemsize == 4
    doc.doc["accessors"].append({"bufferView": doc._view(indices.tobytes(), 34963),
                                 "componentType": 5125, "count": len(indices), "type": "SCALAR"})
    doc.doc["meshes"].append({"name": name, "primitives": [
        {"attributes": attrs, "indices": len(doc.doc["accessors"]) - 1, "material": material,
         "mode": 4}]})
    doc._node({"name": name, "mesh": len(doc.doc["meshes"]) - 1})
