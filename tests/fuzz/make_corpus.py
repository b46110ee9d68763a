#!/usr/bin/env python3
"""Writes the libFuzzer seed corpora under tests/fuzz/corpus/<target>/ (standard library only).

  gltf        the test box as GLB and as JSON with a data URI, a one-triangle GLB with a 2x2 PNG
              texture in a bufferView, a sparse accessor and a node hierarchy, and the broken
              accessor GLB the server tests use
  settings    key=value lines, one setting per line
  cloud_file  small valid cache files in the server/cloud_file.h layout (FNV-1a 64 checksum),
              one with an extent past FLT_MAX (a fixed octree.cpp bug)

Run from anywhere: python3 tests/fuzz/make_corpus.py
"""
import json
import os
import struct
import sys
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "server"))
import scenes  # noqa: E402


def write(target, name, data):
    d = os.path.join(HERE, "corpus", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def png_2x2():
    raw = b"".join(b"\0" + bytes([255, 0, 0, 255, 0, 255, 0, 255]) for _ in range(2))

    def chunk(kind, body):
        return (struct.pack(">I", len(body)) + kind + body +
                struct.pack(">I", zlib.crc32(kind + body) & 0xffffffff))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 2, 2, 8, 6, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def textured_triangle():
    """One textured triangle, indexed, with a sparse POSITION accessor and two nested nodes."""
    binary = bytearray()
    views = []

    def view(data, target=None):
        while len(binary) % 4:
            binary.append(0)
        v = {"buffer": 0, "byteOffset": len(binary), "byteLength": len(data)}
        if target:
            v["target"] = target
        views.append(v)
        binary.extend(data)
        return len(views) - 1

    pos = view(struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0), 34962)
    uv = view(struct.pack("<6f", 0, 0, 1, 0, 0, 1), 34962)
    idx = view(struct.pack("<3H", 0, 1, 2), 34963)
    sp_idx = view(struct.pack("<B", 2))
    sp_val = view(struct.pack("<3f", 0, 0.5, 0))
    img = view(png_2x2())
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"children": [1], "translation": [0, 0, -2]},
                  {"mesh": 0, "rotation": [0, 0, 0, 1], "scale": [1, 1, 1]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1},
                                    "indices": 2, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}},
                       "emissiveFactor": [1, 1, 1], "doubleSided": True}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"wrapS": 33071, "wrapT": 10497}],
        "images": [{"bufferView": img, "mimeType": "image/png"}],
        "accessors": [
            {"bufferView": pos, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0],
             "sparse": {"count": 1, "indices": {"bufferView": sp_idx, "componentType": 5121},
                        "values": {"bufferView": sp_val}}},
            {"bufferView": uv, "componentType": 5126, "count": 3, "type": "VEC2"},
            {"bufferView": idx, "componentType": 5123, "count": 3, "type": "SCALAR"},
        ],
        "bufferViews": views,
        "buffers": [{"byteLength": len(binary)}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.01}}],
    }
    return doc, bytes(binary)


def fnv1a64(data):
    h = 0xcbf29ce484222325
    for b in data:
        h = ((h ^ b) * 0x100000001b3) & 0xffffffffffffffff
    return h


def cloud_file(key, n, include_emission=True, leaf_size=2, position=None, glossy=(),
               one_back=False):
    """A valid cache file (format 3): n surfels on the unit square (or at position(i)), normals
    +z; the surfels listed in `glossy` carry one vMF lobe each; with `one_back`, the cloud one
    bounce back too (its own radiance and lobes)."""
    def s(text):
        b = text.encode()
        return struct.pack("<I", len(b)) + b

    def vec3s(fn):
        return b"".join(struct.pack("<3f", *fn(i)) for i in range(n))

    p = s(key) + struct.pack("<BiBfQ", int(include_emission), leaf_size, 1, 0.05, n)
    p += vec3s(position or (lambda i: ((i % 4) / 4.0, (i // 4) / 4.0, 0.0)))  # positions
    p += vec3s(lambda i: (0.0, 0.0, 1.0))  # normals
    p += struct.pack("<%df" % n, *([0.05] * n))  # areas
    p += vec3s(lambda i: (0.5, 0.5, 0.5))  # albedo
    p += vec3s(lambda i: (1.0 if i == 0 else 0.0, 0.0, 0.0))  # emission
    p += vec3s(lambda i: (0.1, 0.2, 0.3))  # reflected
    p += struct.pack("<%dI" % n, *range(n))  # triangle
    p += vec3s(lambda i: (0.1, 0.0, 0.0))  # edge1
    p += vec3s(lambda i: (0.0, 0.1, 0.0))  # edge2
    g = sorted(glossy)
    p += struct.pack("<iQQ", 3, len(g), len(g))  # max_lobes, glossy surfels, lobes
    p += struct.pack("<%dI" % len(g), *g)
    def lobes():
        out = b""
        if g:
            out += struct.pack("<%dI" % (len(g) + 1), *range(len(g) + 1))  # lobe offsets
        for _ in g:
            out += struct.pack("<3f3ff", 0.2, 0.2, 0.2, 0.0, 0.6, 0.8, 30.0)  # amplitude, mean, kappa
        return out
    p += lobes()
    p += struct.pack("<B", int(one_back))
    if one_back:
        p += vec3s(lambda i: (0.05, 0.1, 0.15)) + struct.pack("<Q", len(g)) + lobes()
    p += struct.pack("<I", 1) + s("bake") + struct.pack("<d", 1.5)
    p += struct.pack("<I", 2) + s("surfels") + struct.pack("<d", n) + s("triangles") + \
        struct.pack("<d", 2)
    return b"PBGICLD\0" + struct.pack("<IIQQ", 3, 0, len(p), fnv1a64(p)) + p


def main():
    write("gltf", "box.glb", scenes.box_glb())
    write("gltf", "box.gltf", scenes.box_gltf())
    write("gltf", "broken_accessor.glb", scenes.broken_accessor_glb())
    tri = textured_triangle()
    write("gltf", "textured_triangle.glb", scenes.to_glb(*tri))
    write("gltf", "textured_triangle.gltf", scenes.to_gltf(*tri))
    write("gltf", "minimal.gltf", json.dumps({"asset": {"version": "2.0"}}).encode())

    write("settings", "defaults", b"method=pbgi\nbounces=1\nspp=1\n")
    write("settings", "preset", b"preset=draft\nbounces=3\nseed=42\n")
    write("settings", "step1", b"surfel_count=5000\nsurfel_spacing=0.01\nleaf_size=16\n"
          b"cluster_sh=false\nsh_tolerance=0.1\n")
    write("settings", "step2", b"max_solid_angle=0.003\nmicrobuffer_res=16\narea_lights=surfels\n"
          b"direct_samples=4\n")
    write("settings", "output", b"method=pathtrace\naovs=false\nhalf_float=true\npreset=final\n")

    write("cloud_file", "empty.pbgicld", cloud_file("k", 0))
    write("cloud_file", "one.pbgicld", cloud_file("scene/abc|bake", 1))
    write("cloud_file", "sixteen.pbgicld", cloud_file("v1|0123456789abcdef", 16, leaf_size=3))
    write("cloud_file", "glossy.pbgicld", cloud_file("glossy", 16, leaf_size=3, glossy=(1, 5, 6)))
    write("cloud_file", "one_back.pbgicld",
          cloud_file("back", 16, leaf_size=3, glossy=(1, 5, 6), one_back=True))
    # Regression: finite positions whose extent overflows to +inf (NaN Morton input, octree.cpp).
    write("cloud_file", "inf_extent.pbgicld",
          cloud_file("wide", 3, position=lambda i: ((i - 1) * 3e38, 0.0, 0.0)))


if __name__ == "__main__":
    main()
