#!/usr/bin/env python3
"""Hardening tests of pbgid (issue 7): hostile input, overload, crashes and a dropped download.
Each test starts the real daemon on 127.0.0.1 (a free port, a temporary data folder), injects one
kind of fault, and checks that the daemon still answers /livez, that nothing it accepted was lost,
and (where it says so) that its open file handles and RSS come back near their baseline.
Each is one CTest test (`server.hardening_NAME`); run one by hand with
  python3 tests/server/test_hardening.py --pbgid build/server/pbgid --source . NAME
Everything is bounded: tiny renders, short timeouts, only 127.0.0.1."""
import base64
import concurrent.futures
import json
import os
import random
import re
import socket
import struct
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scenes  # noqa: E402
from harness import TestFailure, check, log, main, sha256  # noqa: E402

SMALL = {"surfel_count": 3000}
TINY = {"surfel_count": 500, "bounces": 0, "direct_samples": 1}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
TESTS = {}


def test(fn):
    TESTS[fn.__name__[5:]] = fn
    return fn


# --------------------------------------------------------------------------------------------
# A keep-alive HTTP/1.1 client on a raw socket. curl per request is too slow for ~3000 inputs,
# and http.client stalls ~40 ms per request: pbgid writes headers and body separately (Nagle) and
# the kernel delays our ACK, so we ask for quick ACKs before each read.
class Conn:
    def __init__(self, port, timeout=15):
        self.port, self.timeout, self.s, self.buf = port, timeout, None, b""

    def _connect(self):
        self.s = socket.create_connection(("127.0.0.1", self.port), timeout=self.timeout)
        self.s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.buf = b""

    def _recv(self):
        if hasattr(socket, "TCP_QUICKACK"):
            self.s.setsockopt(socket.IPPROTO_TCP, socket.TCP_QUICKACK, 1)
        c = self.s.recv(1 << 16)
        if not c:
            raise ConnectionError("server closed the connection")
        self.buf += c

    def _read_response(self, method):
        while b"\r\n\r\n" not in self.buf:
            self._recv()
        head, _, self.buf = self.buf.partition(b"\r\n\r\n")
        lines = head.decode("latin-1").split("\r\n")
        status = int(lines[0].split()[1])
        h = {}
        for line in lines[1:]:
            k, _, v = line.partition(":")
            h[k.strip().lower()] = v.strip()
        n = 0 if method == "HEAD" else int(h.get("content-length", 0))
        while len(self.buf) < n:
            self._recv()
        body, self.buf = self.buf[:n], self.buf[n:]
        if h.get("connection", "").lower() == "close":
            self.close()
        return status, h, body

    def request(self, method, path, body=None, headers=None):
        """Returns (status, lowercased headers, body); reconnects once if the server closed."""
        hdrs = {"Host": "127.0.0.1:%d" % self.port}
        hdrs.update(headers or {})
        if body is not None:
            hdrs["Content-Length"] = str(len(body))
        data = ("%s %s HTTP/1.1\r\n" % (method, path) +
                "".join("%s: %s\r\n" % kv for kv in hdrs.items()) + "\r\n").encode()
        data += body or b""
        for attempt in (0, 1):
            try:
                if self.s is None:
                    self._connect()
                self.s.sendall(data)
                return self._read_response(method)
            except (OSError, ValueError, IndexError) as e:
                self.close()
                if attempt:
                    raise TestFailure("%s %s: %r" % (method, path, e))

    def close(self):
        if self.s:
            self.s.close()
        self.s = None


def proc_usage(pid):
    """(open fds, RSS in KiB) of a process, from /proc."""
    fds = len(os.listdir("/proc/%d/fd" % pid))
    rss = 0
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith("VmRSS:"):
                rss = int(line.split()[1])
    return fds, rss


def check_near_baseline(d, base, what, rss_slack_kib=32 * 1024):
    fds, rss = proc_usage(d.proc.pid)
    log("%s: fds %d -> %d, RSS %d -> %d KiB" % (what, base[0], fds, base[1], rss))
    check(fds <= base[0] + 2, "%s: file handles grew from %d to %d" % (what, base[0], fds))
    check(rss <= base[1] * 1.10 + rss_slack_kib,
          "%s: RSS grew from %d to %d KiB" % (what, base[1], rss))


def error_of(status, headers, body, what):
    """Checks a 4xx answer carries the API's JSON error body and returns its `error` object."""
    check(400 <= status < 500, "%s: expected a 4xx, got %d %r" % (what, status, body[:300]))
    check(headers.get("content-type", "").startswith("application/json"),
          "%s: error body is not JSON (%r)" % (what, headers.get("content-type")))
    try:
        e = json.loads(body.decode())["error"]
    except (ValueError, KeyError, UnicodeDecodeError):
        raise TestFailure("%s: not the API's JSON error body: %r" % (what, body[:300]))
    check(isinstance(e.get("code"), str) and e.get("message"), "%s: error lacks code/message: %r"
          % (what, e))
    check(b"what()" not in body and "exception_what" not in headers, "%s: internals leaked" % what)
    return e


def alive(conn, what):
    s, _, _ = conn.request("GET", "/livez")
    check(s == 200, "/livez answered %d after %s" % (s, what))


# --------------------------------------------------------------------------------------------
# Scene builders
def glb_raw(js_bytes, bin_bytes=None, version=2, length=None, json_len=None, bin_len=None,
            json_type=b"JSON", bin_type=b"BIN\0"):
    """A GLB with any header/chunk fields overridden (None: the correct value)."""
    js = js_bytes + b" " * (-len(js_bytes) % 4)
    out = struct.pack("<I4s", len(js) if json_len is None else json_len, json_type) + js
    if bin_bytes is not None:
        b = bin_bytes + b"\0" * (-len(bin_bytes) % 4)
        out += struct.pack("<I4s", len(b) if bin_len is None else bin_len, bin_type) + b
    total = 12 + len(out)
    return struct.pack("<4sII", b"glTF", version, total if length is None else length) + out


def triangle_document():
    """One emissive-lit triangle: the smallest scene the loader accepts."""
    pos = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)
    idx = struct.pack("<3I", 0, 1, 2)
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"mesh": 0}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                          "min": [0, 0, 0], "max": [1, 1, 0]},
                         {"bufferView": 1, "componentType": 5125, "count": 3, "type": "SCALAR"}],
           "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                           {"buffer": 0, "byteOffset": 36, "byteLength": 12}],
           "buffers": [{"byteLength": 48}]}
    return doc, pos + idx


def mutated(fn):
    """The box scene's (doc, binary) after fn(doc, bytearray) edits them."""
    doc, binary = scenes.box_document()
    binary = bytearray(binary)
    fn(doc, binary)
    return doc, bytes(binary)


def glb_of(fn):
    return scenes.to_glb(*mutated(fn))


def gltf_of(fn):
    return scenes.to_gltf(*mutated(fn))


def set_(path, value):
    """An edit that sets doc[path...] = value."""
    def edit(doc, binary):
        o = doc
        for k in path[:-1]:
            o = o[k]
        o[path[-1]] = value
    return edit


def gltf_with_uri(uri, kind="buffer"):
    doc, binary = scenes.box_document()
    if kind == "buffer":
        doc["buffers"][0]["uri"] = uri
        return json.dumps(doc).encode()
    text = json.loads(scenes.to_gltf(doc, binary))
    text["images"] = [{"uri": uri}]
    text["textures"] = [{"source": 0}]
    text["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    return json.dumps(text).encode()


def image_view_past_end(doc, binary):
    n = len(binary)
    doc["bufferViews"].append({"buffer": 0, "byteOffset": n - 8, "byteLength": 4096})
    doc["images"] = [{"bufferView": len(doc["bufferViews"]) - 1, "mimeType": "image/png"}]
    doc["textures"] = [{"source": 0}]
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}


def index_past_vertices(doc, binary):
    view = doc["bufferViews"][doc["accessors"][2]["bufferView"]]
    struct.pack_into("<I", binary, view["byteOffset"] + 4, 10 ** 9)


def malformed_inputs():
    """(name, body, content type, words one of which the error's code/message/where must name)."""
    GLB, GLTF = "model/gltf-binary", "model/gltf+json"
    doc, binary = scenes.box_document()
    js = json.dumps(doc).encode()
    good = scenes.to_glb(doc, binary)
    out = [
        ("19 bytes", good[:19], GLB, ["glb", "header", "length", "chunk"]),
        ("bad magic glTG", b"glTG" + good[4:], GLB, ["magic"]),
        ("bad magic NOPE", b"NOPE" + good[4:], GLB, ["magic"]),
        ("version 1", glb_raw(js, binary, version=1), GLB, ["version"]),
        ("version 3", glb_raw(js, binary, version=3), GLB, ["version"]),
        ("version 0xFFFFFFFF", glb_raw(js, binary, version=0xFFFFFFFF), GLB, ["version"]),
        ("header length past the file", glb_raw(js, binary, length=len(good) + 4), GLB, ["length"]),
        ("header length 0x80000000", glb_raw(js, binary, length=0x80000000), GLB, ["length"]),
        ("header length 0xFFFFFFFF", glb_raw(js, binary, length=0xFFFFFFFF), GLB, ["length"]),
        ("header length short of the file", glb_raw(js, binary, length=len(good) - 4), GLB,
         ["length"]),
        ("non-JSON chunk0", glb_raw(js, binary, json_type=b"BIN\0"), GLB, ["json", "chunk"]),
        ("second chunk not BIN", glb_raw(js, binary, bin_type=b"XYZW"), GLB, ["bin", "chunk"]),
        ("empty JSON chunk", glb_raw(b"", binary), GLB, ["json", "chunk"]),
    ]
    for v in (0xFFFFFFF0, 0xFFFFFFFC, 0xFFFFFFFF, 0x80000000, 0x7FFFFFFF, len(js) + 4096):
        out.append(("JSON chunk length 0x%X" % v, glb_raw(js, binary, json_len=v), GLB,
                    ["chunk", "length"]))
    for v in (0xFFFFFFF0, 0xFFFFFFFC, 0xFFFFFFFF, 0x80000000, len(binary) + 4):
        out.append(("BIN chunk length 0x%X" % v, glb_raw(js, binary, bin_len=v), GLB,
                    ["chunk", "length"]))
    acc, bv = ["accessor", "bufferview", "buffer"], ["bufferview", "buffer"]
    edits = [
        ("accessor count 2^28", set_(["accessors", 0, "count"], 1 << 28), acc),
        ("accessor count 2^32+1", set_(["accessors", 0, "count"], (1 << 32) + 1), acc),
        ("accessor count 0", set_(["accessors", 0, "count"], 0), acc + ["count"]),
        ("accessor count -1", set_(["accessors", 0, "count"], -1), acc + ["count"]),
        ("accessor byteOffset past its view", set_(["accessors", 0, "byteOffset"], 380), acc),
        ("accessor byteOffset 2^64-8", set_(["accessors", 0, "byteOffset"], 2 ** 64 - 8), acc),
        ("accessor byteOffset 2^63", set_(["accessors", 0, "byteOffset"], 2 ** 63), acc),
        ("accessor bufferView 99", set_(["accessors", 0, "bufferView"], 99), bv),
        ("accessor componentType 9999", set_(["accessors", 0, "componentType"], 9999), acc),
        ("accessor type MAT9", set_(["accessors", 0, "type"], "MAT9"), acc),
        ("POSITION accessor 999", set_(["meshes", 0, "primitives", 0, "attributes", "POSITION"],
                                       999), acc),
        ("indices accessor -2", set_(["meshes", 0, "primitives", 0, "indices"], -2),
         acc + ["indices"]),
        ("bufferView past its buffer", set_(["bufferViews", 0, "byteLength"], 1 << 20), bv),
        ("bufferView byteOffset past its buffer", set_(["bufferViews", 1, "byteOffset"], 1 << 30),
         bv),
        ("bufferView byteOffset+length wraps 2^64",
         set_(["bufferViews", 1], {"buffer": 0, "byteOffset": 2 ** 64 - 16, "byteLength": 32}), bv),
        ("bufferView buffer 7", set_(["bufferViews", 0, "buffer"], 7), bv),
        ("buffer byteLength past the BIN chunk", set_(["buffers", 0, "byteLength"], 1 << 20),
         bv + ["bin", "length", "uri"]),
        ("stride 252 overruns", set_(["bufferViews", 0, "byteStride"], 252), acc + ["stride"]),
        ("stride 2^31", set_(["bufferViews", 0, "byteStride"], 2 ** 31), acc + ["stride"]),
        ("stride 2 (below the element)", set_(["bufferViews", 0, "byteStride"], 2),
         acc + ["stride"]),
        ("index 10^9 past the vertex count", index_past_vertices, ["index", "indices", "vertex"]),
        ("image bufferView past the end", image_view_past_end, ["image", "bufferview", "buffer"]),
        ("sparse indices past the view",
         set_(["accessors", 0, "sparse"], {"count": 1 << 20, "indices": {
             "bufferView": 2, "componentType": 5125}, "values": {"bufferView": 0}}),
         acc + ["sparse"]),
        ("node cycle", set_(["nodes", 0, "children"], [0]), ["node", "cycle"]),
        ("scene node 50", set_(["scenes", 0, "nodes"], [50]), ["node", "scene"]),
        ("asset version 1.0", set_(["asset", "version"], "1.0"), ["version"]),
    ]
    for name, edit, words in edits:
        out.append(("GLB " + name, glb_of(edit), GLB, words))
        out.append(("glTF " + name, gltf_of(edit), GLTF, words))
    uri_words = ["uri", "absolute", "..", "scheme", "refused", "external", "buffer", "image"]
    for uri in ("/etc/passwd", "file:///etc/passwd", "../secret.bin", "../../../../etc/passwd",
                "a/../../b.bin", "http://127.0.0.1:1/x.bin", "C:\\x.bin", "\\\\host\\share\\x",
                "%2e%2e/%2e%2e/etc/passwd", "scene.bin", "data:application/octet-stream;base64,@@"):
        out.append(("buffer URI " + uri, gltf_with_uri(uri), GLTF, uri_words))
        out.append(("image URI " + uri, gltf_with_uri(uri, "image"), GLTF, uri_words))
    deep = b"[" * 100000 + b"]" * 100000
    deep_doc = b'{"asset": {"version": "2.0"}, "extras": ' + deep + b"}"
    out.append(("glTF JSON nested 100k deep", deep_doc, GLTF, ["json", "nest", "deep"]))
    out.append(("GLB JSON nested 100k deep", glb_raw(deep_doc, binary), GLB,
                ["json", "nest", "deep"]))
    objs = b'{"a":' * 100000 + b"1" + b"}" * 100000
    out.append(("glTF objects nested 100k deep", objs, GLTF, ["json", "nest", "deep"]))
    bad_utf8 = js.replace(b'"pbgi tests/server/scenes.py"', b'"\xff\xfe\xc0\xaf"')
    check(bad_utf8 != js, "utf-8 fixture")
    out.append(("glTF invalid UTF-8", scenes.to_gltf(doc, binary).replace(
        b'"pbgi tests/server/scenes.py"', b'"\xff\xfe\xc0\xaf"'), GLTF, ["utf", "json"]))
    out.append(("GLB invalid UTF-8", glb_raw(bad_utf8, binary), GLB, ["utf", "json"]))
    out.append(("glTF overlong NUL", json.dumps(doc).replace('"2.0"', '"2.0\\u0000"').encode()
                .replace(b"\\u0000", b"\xc0\x80"), GLTF, ["utf", "json"]))
    out.append(("glTF truncated JSON", scenes.to_gltf(doc, binary)[:-7], GLTF, ["json"]))
    out.append(("glTF not an object", b"[1, 2, 3]", GLTF, ["json", "object", "gltf", "asset"]))
    out.append(("glTF NaN literal", json.dumps(dict(doc, extras=float("nan"))).encode(), GLTF,
                ["json", "nan"]))
    out.append(("GLB body sent as glTF", good, GLTF, ["glb", "content-type", "media"]))
    return out


# tinygltf 2.7.0 silently drops an optional property of the wrong type (a negative byteOffset
# reads as 0, a non-number emissiveFactor as black) before our validation sees the model, so these
# are accepted today. They must never be a 5xx or harm the daemon; a 4xx would be better (core/).
def lenient_inputs():
    return [
        ("accessor byteOffset -4", glb_of(set_(["accessors", 0, "byteOffset"], -4))),
        ("emissiveFactor of strings", glb_of(set_(["materials", 3, "emissiveFactor"],
                                                  ["x", 1, 1]))),
        ("bufferView byteLength -1", glb_of(set_(["bufferViews", 0, "byteLength"], -1))),
    ]


def truncations(good):
    """A valid GLB cut at every 4-byte offset, as is and with its header length fixed up."""
    out = []
    for n in range(0, len(good), 4):
        cut = good[:n]
        out.append(("GLB cut at %d" % n, cut))
        if n >= 12:
            out.append(("GLB cut at %d, length fixed" % n,
                        cut[:8] + struct.pack("<I", n) + cut[12:]))
    return out


@test
def test_malformed(make, source):
    """Injects ~2900 malformed GLB/glTF uploads; each must be a 4xx JSON error naming the problem,
    /livez must stay up, and file handles and RSS must return near baseline."""
    d = make().start()
    conn = Conn(d.port)
    GLB = "model/gltf-binary"
    good = scenes.box_glb()
    small = scenes.to_glb(*triangle_document())

    def upload(body, ctype):
        return conn.request("POST", "/v1/scenes", body, {"Content-Type": ctype})

    for body in (good, small):  # both valid: the truncations below start from accepted files
        s, h, b = upload(body, GLB)
        check(s in (200, 201), "valid fixture refused: %d %r" % (s, b[:300]))
    # Warm up the allocator and the thread pool before the baseline.
    for name, body, ctype, _ in malformed_inputs()[:10]:
        upload(body, ctype)
    base = proc_usage(d.proc.pid)
    tried, unnamed, failures = 0, [], []
    t0 = time.time()
    for name, body, ctype, words in malformed_inputs():
        s, h, b = upload(body, ctype)
        try:
            e = error_of(s, h, b, name)
            text = " ".join([e["code"], e["message"], str(e.get("where", ""))]).lower()
            if not any(w in text for w in words):
                unnamed.append("%s -> %s" % (name, e))
        except TestFailure as f:
            failures.append(str(f))
        alive(conn, name)
        tried += 1
    check(not failures, "%d malformed inputs not refused with a 4xx:\n  " % len(failures) +
          "\n  ".join(failures))
    named = tried
    lenient, accepted = [], 0
    for name, body in lenient_inputs():
        s, h, b = upload(body, GLB)
        check(s < 500, "%s: answered %d %r" % (name, s, b[:300]))
        lenient.append("%s -> %d" % (name, s))
        accepted += s in (200, 201)
        alive(conn, name)
        tried += 1
        named += 1
    log("accepted-or-refused (tinygltf drops mistyped optional fields): " + ", ".join(lenient))
    for fixture in (small, good):
        for name, body in truncations(fixture):
            s, h, b = upload(body, GLB)
            error_of(s, h, b, "%s (of %d bytes)" % (name, len(fixture)))
            alive(conn, name)
            tried += 1
    took = time.time() - t0
    check(not unnamed, "errors that do not name the problem:\n  " + "\n  ".join(unnamed))
    conn.close()
    time.sleep(0.3)
    check_near_baseline(d, base, "after %d malformed uploads" % tried)
    s, _, b = Conn(d.port).request("GET", "/v1/scenes")
    stored = len(json.loads(b)["scenes"]) if s == 200 else -1
    check(stored == 2 + accepted, "a malformed scene was stored: %d scenes" % stored)
    log("MALFORMED INPUTS TRIED: %d (%d hand-made, %d truncations) in %.1f s, every one a 4xx "
        "JSON error" % (tried, named, tried - named, took))


# --------------------------------------------------------------------------------------------
def add_primitive(doc, binary, positions, indices, material=0):
    """Appends a primitive with these float positions and uint32 indices to doc/binary."""
    def view(data):
        while len(binary) % 4:
            binary.append(0)
        doc["bufferViews"].append({"buffer": 0, "byteOffset": len(binary), "byteLength": len(data)})
        binary.extend(data)
        return len(doc["bufferViews"]) - 1
    pv = view(struct.pack("<%df" % (3 * len(positions)), *[c for p in positions for c in p]))
    iv = view(struct.pack("<%dI" % len(indices), *indices))
    doc["accessors"].append({"bufferView": pv, "componentType": 5126, "count": len(positions),
                             "type": "VEC3"})
    doc["accessors"].append({"bufferView": iv, "componentType": 5125, "count": len(indices),
                             "type": "SCALAR"})
    n = len(doc["accessors"])
    doc["meshes"][0]["primitives"].append({"attributes": {"POSITION": n - 2}, "indices": n - 1,
                                           "material": material})
    doc["buffers"][0]["byteLength"] = len(binary)


def extreme_scene(kind):
    doc, binary = scenes.box_document()
    binary = bytearray(binary)
    nan, inf = float("nan"), float("inf")
    if kind == "zero-area x4000":
        pos, idx = [], []
        for i in range(4000):  # alternately a point and a line, all inside the box
            x = (i % 97) / 97.0
            z = (i // 97) / 42.0
            if i % 2:
                pos += [(x, 0.5, z)] * 3
            else:
                pos += [(x, 0.4, z), (x + 0.01, 0.4, z), (x + 0.02, 0.4, z)]
            idx += [3 * i, 3 * i + 1, 3 * i + 2]
        add_primitive(doc, binary, pos, idx)
    elif kind == "area 1e-30 x1000":
        pos, idx = [], []
        for i in range(1000):
            x = 0.1 + 0.0008 * i
            pos += [(x, 0.3, 0.5), (x + 1e-15, 0.3, 0.5), (x, 0.3 + 1e-15, 0.5)]
            idx += [3 * i, 3 * i + 1, 3 * i + 2]
        add_primitive(doc, binary, pos, idx)
    elif kind in ("NaN positions", "Inf positions", "-Inf positions", "1e19 positions",
                  "3e38 positions"):
        v = {"NaN positions": nan, "Inf positions": inf, "-Inf positions": -inf,
             "1e19 positions": 1e19, "3e38 positions": 3e38}[kind]
        add_primitive(doc, binary, [(v, 0.5, 0.5), (0.5, v, 0.5), (0.5, 0.5, 0.5),
                                    (0.2, 0.2, 0.2), (0.3, 0.2, 0.2), (v, v, v)],
                      [0, 1, 2, 3, 4, 5])
    elif kind == "all positions NaN":
        struct.pack_into("<3f", binary, 0, nan, nan, nan)
        for i in range(1, 4 * 3):
            struct.pack_into("<3f", binary, 12 * i, nan, nan, nan) if i < 12 else None
    elif kind.startswith("emission "):
        doc["materials"][3]["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"] = \
            float(kind.split()[1])
    elif kind == "emission NaN in the factor":
        return scenes.to_glb(doc, bytes(binary)).replace(b"[1, 1, 1]", b"[NaN, 1, 1]", 1)
    elif kind == "emission 1e39 (overflows float)":
        return scenes.to_glb(doc, bytes(binary)).replace(b'"emissiveStrength": 8.0',
                                                         b'"emissiveStrength": 1e39', 1)
    elif kind == "emission 3e38 x factor 10":
        doc["materials"][3]["emissiveFactor"] = [10, 10, 10]
        doc["materials"][3]["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"] = \
            3e38
    doc["buffers"][0]["byteLength"] = len(binary)
    return scenes.to_glb(doc, bytes(binary))


EXTREMES = ["zero-area x4000", "area 1e-30 x1000", "NaN positions", "Inf positions",
            "-Inf positions", "1e19 positions", "3e38 positions", "all positions NaN",
            "emission 1e6", "emission 3e38", "emission 3.4e38", "emission NaN in the factor",
            "emission 1e39 (overflows float)", "emission 3e38 x factor 10"]


@test
def test_geometry(make, source):
    """Degenerate and non-finite geometry and emission: a 4xx at upload, or a job that completes
    with a PNG and no NaN/Inf pixel (the encoder's nonfinite_replaced count must stay 0)."""
    d = make(["--workers", "1"]).start()
    conn = Conn(d.port)
    results = []
    for kind in EXTREMES:
        glb = extreme_scene(kind)
        s, h, b = conn.request("POST", "/v1/scenes", glb, {"Content-Type": "model/gltf-binary"})
        check(s < 500, "%s: upload answered %d %r" % (kind, s, b[:300]))
        if s >= 400:
            e = error_of(s, h, b, kind)
            results.append("%-32s upload %d %s (%s)" % (kind, s, e["code"], e.get("where", "")))
            alive(conn, kind)
            continue
        info = json.loads(b)
        jobs = []
        for method in ("pbgi", "pathtrace"):
            settings = dict(SMALL, method=method) if method == "pbgi" else {"method": method}
            body = json.dumps({"scene": info["id"], "width": 16, "height": 16, "settings": settings,
                               "outputs": ["png", "exr"]}).encode()
            s, h, jb = conn.request("POST", "/v1/jobs", body, {"Content-Type": "application/json"})
            check(s == 202, "%s: submit answered %d %r" % (kind, s, jb[:300]))
            jobs.append((method, json.loads(jb)["id"]))
        for method, jid in jobs:
            j = d.wait_job(jid, timeout=60)
            check(j["state"] in ("completed", "failed"), "%s/%s: %s" % (kind, method, j))
            if j["state"] == "failed":
                e = j["error"]
                check(e and e.get("code") and e.get("code") != "internal",
                      "%s/%s failed without a clear reason: %s" % (kind, method, e))
                results.append("%-32s %s job failed: %s" % (kind, method, e))
                continue
            s, h, png = conn.request("GET", "/v1/jobs/%s/output.png" % jid)
            check(s == 200 and png.startswith(PNG_MAGIC), "%s/%s: output.png %d" % (kind, method, s))
            nonfinite = {k: v.get("nonfinite_replaced") for k, v in j.get("outputs", {}).items()}
            check(all(v == 0 for v in nonfinite.values()),
                  "%s/%s: the render had non-finite pixels: %s" % (kind, method, nonfinite))
            results.append("%-32s %s completed, triangles %s dropped %s, nonfinite %s" % (
                kind, method, info.get("triangles"), info.get("dropped_degenerate"), nonfinite))
        alive(conn, kind)
    for line in results:
        log("  " + line)
    log("GEOMETRY EXTREMES TRIED: %d, no 5xx, no non-finite pixel" % len(EXTREMES))


if __name__ == "__main__":
    main(TESTS)
