#!/usr/bin/env python3
"""Checks the bench's extensions of the Cycles peer (cycles_render.py) against analytic images:
a directional light (with a box casting a shadow), a spot light (its cone falloff across the
floor) and a base-colour texture (bilinear, sRGB) under a directional light. Each scene is one
floor plane (albedo 0.5) seen from straight above, so with bounces 0 (direct light only) the
radiance is albedo / pi x E x cos, where E is the light's irradiance (directional: intensity;
spot: I cos / d^2 x the glTF cone falloff). The analytic image is box-filtered (4 x 4 rays per
pixel, the renderers' pixel filter); pbgi renders the same scenes as a cross-check.

Prints, per scene and renderer, the ratio of summed radiance (renderer / analytic), the mean
and the 99th percentile of the per-pixel relative error. Python 3 standard library, Blender
(`blender` on PATH), oiiotool; pbgi from --pbgi.

Usage: python3 bench/cycles/verify.py [--pbgi build/client/pbgi] [--spp 64] [--res 64] [--keep DIR]
"""
import argparse
import math
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "examples"))
from gltf_util import Document, Mesh, png_rgb  # noqa: E402

ALBEDO = 0.5
CAM_H = 1.0
YFOV = math.radians(90.0)
# straight down: -90 degrees about x (glTF camera looks down -Z); image up is world -z
CAM_ROT = [-math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)]
BOX = ((-0.15, 0.0, -0.15), (0.15, 0.3, 0.15))
SUN_T = (0.6, -0.8, 0.0)  # direction the sunlight travels (unit)
SUN_E = 2.0
SPOT_P, SPOT_TARGET = (0.2, 1.5, 0.1), (0.0, 0.0, 0.0)
SPOT_I, SPOT_INNER, SPOT_OUTER = 3.0, math.radians(15.0), math.radians(30.0)
TEX = [[(255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 255)],
       [(128, 128, 128), (255, 255, 0), (0, 255, 255), (64, 32, 200)],
       [(10, 200, 90), (250, 120, 30), (30, 30, 30), (180, 180, 255)],
       [(90, 0, 180), (200, 255, 200), (255, 64, 128), (0, 0, 0)]]


def srgb_to_linear(v):
    return v / 12.92 if v <= 0.04045 else ((v + 0.055) / 1.055) ** 2.4


def normalize(a):
    n = math.sqrt(sum(x * x for x in a))
    return tuple(x / n for x in a)


def floor_mesh(with_uv):
    m = Mesh()
    m.add_quad([(-1.5, 0, -1.5), (1.5, 0, -1.5), (1.5, 0, 1.5), (-1.5, 0, 1.5)], (0, 1, 0))
    # uv = ((x + 1.5) / 3, (z + 1.5) / 3): u along +x, v along +z
    m.uvs = [((p[0] + 1.5) / 3.0, (p[2] + 1.5) / 3.0) for p in m.positions] if with_uv else []
    return m


def scene(kind, path):
    doc = Document("pbgi bench/cycles/verify.py")
    if kind == "texture":
        png = png_rgb(4, 4, lambda x, y: TEX[y][x])
        mat = doc.material("floor", (ALBEDO, ALBEDO, ALBEDO), texture_png=png)
        doc.doc["samplers"][0]["magFilter"] = 9729
    else:
        mat = doc.material("floor", (ALBEDO, ALBEDO, ALBEDO))
    parts = [(floor_mesh(kind == "texture"), mat)]
    if kind == "sun":
        box = Mesh()
        box.add_box(*BOX)
        box.uvs = []
        parts.append((box, mat))
    doc.mesh_node("floor", parts)
    if kind in ("sun", "texture"):
        o = (-2.0, 2.0, 0.0)
        doc.light("directional", o, (1.0, 0.8, 0.6), SUN_E,
                  target=tuple(a + b for a, b in zip(o, SUN_T)))
    else:
        doc.light("spot", SPOT_P, (1.0, 0.9, 0.7), SPOT_I, target=SPOT_TARGET,
                  inner_deg=math.degrees(SPOT_INNER), outer_deg=math.degrees(SPOT_OUTER))
    doc.doc.setdefault("cameras", []).append({"type": "perspective", "perspective": {
        "yfov": YFOV, "aspectRatio": 1.0, "znear": 0.01, "zfar": 100.0}})
    doc._node({"name": "camera", "camera": 0, "translation": [0.0, CAM_H, 0.0],
               "rotation": CAM_ROT})
    doc.write_gltf(path)


def hit_box(o, d):
    """Nearest t > 1e-6 where the ray o + t d enters BOX, with the face normal, else None."""
    t0, t1, axis, sign = -1e30, 1e30, -1, 0.0
    for k in range(3):
        lo, hi = BOX[0][k], BOX[1][k]
        if abs(d[k]) < 1e-12:
            if o[k] < lo or o[k] > hi:
                return None
            continue
        a, b = (lo - o[k]) / d[k], (hi - o[k]) / d[k]
        s = -1.0 if d[k] > 0 else 1.0  # the face entered faces against the ray
        if a > b:
            a, b = b, a
        if a > t0:
            t0, axis, sign = a, k, s
        t1 = min(t1, b)
    if t0 > t1 or t1 < 1e-6:
        return None
    if t0 < 1e-6:
        return None
    n = [0.0, 0.0, 0.0]
    n[axis] = sign
    return t0, tuple(n)


def texture_linear(u, v):
    """Bilinear, REPEAT, texel centres at (i + 0.5) / 4, on sRGB-decoded texels; v runs down."""
    x, y = u * 4 - 0.5, v * 4 - 0.5
    x0, y0 = math.floor(x), math.floor(y)
    fx, fy = x - x0, y - y0
    out = [0.0, 0.0, 0.0]
    for dy, wy in ((0, 1 - fy), (1, fy)):
        for dx, wx in ((0, 1 - fx), (1, fx)):
            t = TEX[(y0 + dy) % 4][(x0 + dx) % 4]
            for k in range(3):
                out[k] += wx * wy * srgb_to_linear(t[k] / 255.0)
    return out


def radiance(kind, px, py, res):
    """Analytic radiance of the ray through image point (px, py) (pixels, y down)."""
    th = math.tan(YFOV / 2)
    x = (2.0 * px / res - 1.0) * th
    y = (1.0 - 2.0 * py / res) * th
    o = (0.0, CAM_H, 0.0)
    d = normalize((x, -1.0, -y))  # right = +x, up = -z, forward = -y
    t, n = CAM_H / -d[1], (0.0, 1.0, 0.0)
    if kind == "sun":
        hb = hit_box(o, d)
        if hb is not None and hb[0] < t:
            t, n = hb
    p = tuple(o[k] + t * d[k] for k in range(3))
    if kind in ("sun", "texture"):
        l = tuple(-c for c in SUN_T)
        cos = sum(a * b for a, b in zip(n, l))
        if cos <= 0:
            return (0.0, 0.0, 0.0)
        if kind == "sun" and hit_box(tuple(p[k] + 1e-5 * n[k] for k in range(3)), l) is not None:
            return (0.0, 0.0, 0.0)
        col = (1.0, 0.8, 0.6)
        alb = (ALBEDO,) * 3 if kind == "sun" else tuple(
            ALBEDO * c for c in texture_linear((p[0] + 1.5) / 3.0, (p[2] + 1.5) / 3.0))
        return tuple(alb[k] / math.pi * SUN_E * col[k] * cos for k in range(3))
    # spot over the floor
    l = tuple(SPOT_P[k] - p[k] for k in range(3))
    d2 = sum(c * c for c in l)
    dist = math.sqrt(d2)
    cos_surf = l[1] / dist
    axis = normalize(tuple(SPOT_TARGET[k] - SPOT_P[k] for k in range(3)))
    cos_off = -sum(l[k] * axis[k] for k in range(3)) / dist
    co, ci = math.cos(SPOT_OUTER), math.cos(SPOT_INNER)
    scale = 1.0 / max(0.001, ci - co)
    att = min(1.0, max(0.0, cos_off * scale - co * scale)) ** 2
    col = (1.0, 0.9, 0.7)
    return tuple(ALBEDO / math.pi * SPOT_I * col[k] * cos_surf / d2 * att for k in range(3))


def analytic(kind, res, ss=4):
    img = []
    for py in range(res):
        for px in range(res):
            acc = [0.0, 0.0, 0.0]
            for sy in range(ss):
                for sx in range(ss):
                    r = radiance(kind, px + (sx + 0.5) / ss, py + (sy + 0.5) / ss, res)
                    acc = [a + b for a, b in zip(acc, r)]
            img.append(tuple(a / (ss * ss) for a in acc))
    return img


def read_rgb(path, tmp):
    rgb = os.path.join(tmp, "rgb.exr")
    subprocess.run(["oiiotool", path, "--ch", "R,G,B", "-d", "float", "-o", rgb], check=True)
    out = subprocess.run(["oiiotool", "--dumpdata", rgb], check=True, capture_output=True,
                         text=True).stdout
    px = []
    for line in out.splitlines():
        if "Pixel (" in line:
            px.append(tuple(float(v) for v in line.split(":", 1)[1].split()))
    return px


def errors(img, ref):
    s_img = sum(sum(p) for p in img)
    s_ref = sum(sum(p) for p in ref)
    rel = sorted(abs(sum(a) - sum(b)) / max(sum(b), 1e-3) for a, b in zip(img, ref))
    return s_img / s_ref, sum(rel) / len(rel), rel[int(0.99 * (len(rel) - 1))]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pbgi", default=os.path.join(ROOT, "build", "client", "pbgi"))
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--res", type=int, default=64)
    ap.add_argument("--keep", help="keep the scenes and images in this folder")
    a = ap.parse_args()
    tmp = a.keep or tempfile.mkdtemp(prefix="pbgi_verify_")
    os.makedirs(tmp, exist_ok=True)
    print("%-8s %-6s %12s %12s %12s" % ("scene", "render", "sum ratio", "mean |rel|", "p99 |rel|"))
    for kind in ("sun", "spot", "texture"):
        g = os.path.join(tmp, kind + ".gltf")
        scene(kind, g)
        ref = analytic(kind, a.res)
        cy = os.path.join(tmp, kind + "_cycles.exr")
        subprocess.run(["blender", "-b", "--factory-startup", "-noaudio", "--python",
                        os.path.join(HERE, "cycles_render.py"), "--", g, cy, "--spp",
                        str(a.spp), "--bounces", "0", "--res", str(a.res), "--threads", "1"],
                       check=True, capture_output=True)
        print("%-8s %-6s %12.5f %12.2e %12.2e" % ((kind, "cycles") + errors(read_rgb(cy, tmp), ref)))
        if os.path.exists(a.pbgi):
            pb = os.path.join(tmp, kind + "_pbgi.exr")
            subprocess.run([a.pbgi, "render", g, "-o", pb, "--width", str(a.res), "--height",
                            str(a.res), "--spp", str(a.spp), "--set", "bounces=0", "--threads",
                            "1"], check=True, capture_output=True)
            print("%-8s %-6s %12.5f %12.2e %12.2e" % ((kind, "pbgi") + errors(read_rgb(pb, tmp), ref)))


if __name__ == "__main__":
    main()
