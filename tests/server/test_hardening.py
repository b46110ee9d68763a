#!/usr/bin/env python3
"""Hardening tests of pbgid (issue 7): hostile input, overload, crashes and a dropped download.
Each test starts the real daemon on 127.0.0.1 (a free port, a temporary data folder), injects one
kind of fault, and checks that the daemon still answers /livez, that nothing it accepted was lost,
and (where it says so) that its open file handles and RSS come back near their baseline.
Each is one CTest test (`server.hardening_NAME`); run one by hand with
  python3 tests/server/test_hardening.py --pbgid build/server/pbgid --source . NAME
Everything is bounded: tiny renders, short timeouts, only 127.0.0.1."""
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
from harness import TestFailure, check, log, main, scaled, sha256  # noqa: E402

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
        self.s = socket.create_connection(("127.0.0.1", self.port), timeout=scaled(self.timeout))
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


# Under AddressSanitizer freed memory sits in its quarantine (256 MB) and every thread keeps its
# own allocator cache, so RSS says nothing there (nor under ThreadSanitizer, whose shadow memory
# grows with every address touched): the sanitizer runs of .ci/run check file handles only.
SANITIZED = bool(os.environ.get("ASAN_OPTIONS") or os.environ.get("TSAN_OPTIONS") or
                 os.environ.get("PBGI_TEST_SANITIZED"))


def check_near_baseline(d, base, what, rss_slack_kib=32 * 1024):
    fds, rss = proc_usage(d.proc.pid)
    log("%s: fds %d -> %d, RSS %d -> %d KiB%s" % (what, base[0], fds, base[1], rss,
                                                  " (sanitizer build: RSS not checked)"
                                                  if SANITIZED else ""))
    check(fds <= base[0] + 2, "%s: file handles grew from %d to %d" % (what, base[0], fds))
    check(SANITIZED or rss <= base[1] * 1.10 + rss_slack_kib,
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


def leaf_paths(o, path=()):
    """Every leaf of a JSON document as a key path."""
    items = o.items() if isinstance(o, dict) else enumerate(o) if isinstance(o, list) else None
    if items is None:
        return [path]
    return [p for k, v in items for p in leaf_paths(v, path + (k,))] or [path]


ODD_VALUES = (-1, 0, 1, 3, 2 ** 31, 2 ** 32 + 1, 2 ** 63, -(2 ** 63), 2 ** 64 - 4, 1e308, -1e-300,
              0.5, "", "x", None, True, [], {}, [0] * 17)


def mutants(count, seed):
    """count seeded random mutants of the box scene, as (name, body, content type): a JSON leaf
    set to an odd value or removed, bytes overwritten anywhere in a GLB, a GLB cut and padded
    with junk, or a random header/chunk length. Some are valid scenes by chance."""
    rng = random.Random(seed)
    GLB, GLTF = "model/gltf-binary", "model/gltf+json"
    doc, binary = scenes.box_document()
    good, leaves = scenes.to_glb(doc, binary), leaf_paths(doc)
    out = []
    for i in range(count):
        kind = i % 4
        if kind == 0:
            d = json.loads(json.dumps(doc))
            path = rng.choice(leaves)
            o = d
            for k in path[:-1]:
                o = o[k]
            if rng.random() < 0.2 and isinstance(o, dict):
                del o[path[-1]]
                what = "without"
            else:
                o[path[-1]] = rng.choice(ODD_VALUES)
                what = "odd"
            ctype = rng.choice((GLB, GLTF))
            body = (scenes.to_glb if ctype == GLB else scenes.to_gltf)(d, binary)
            name = "mutant %d: %s %s" % (i, what, "/".join(map(str, path)))
        elif kind == 1:
            b = bytearray(good)
            for _ in range(rng.randint(1, 8)):
                at = rng.randrange(len(b))
                b[at] = rng.randrange(256)
            body, ctype, name = bytes(b), GLB, "mutant %d: bytes overwritten" % i
        elif kind == 2:
            cut = rng.randrange(len(good))
            body = good[:cut] + bytes(rng.randrange(256) for _ in range(rng.randint(0, 64)))
            ctype, name = GLB, "mutant %d: cut at %d + junk" % (i, cut)
        else:
            b = bytearray(good)
            at = rng.choice((8, 12, 20 + struct.unpack_from("<I", good, 12)[0]))
            struct.pack_into("<I", b, at, rng.choice((0, 1, 4, 0x7FFFFFFF, 0xFFFFFFFF,
                                                      rng.randrange(1 << 32))))
            body, ctype, name = bytes(b), GLB, "mutant %d: length at %d" % (i, at)
        out.append((name, body, ctype))
    return out


@test
def test_malformed(make, source):
    """Injects ~2700 malformed GLB/glTF uploads; each must be a 4xx JSON error naming the problem,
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
    # Random mutants (HARDENING_MUTANTS, 0 here; bench/malformed.sh adds 7,305 for 10,000 in
    # all): each is refused with a 4xx JSON error or, valid by chance, stored and deleted again;
    # never a 5xx, and the daemon keeps answering.
    n_mutants = env_int("HARDENING_MUTANTS", 0)
    mutant_seed = env_int("HARDENING_SEED", int(time.time()))
    mutants_refused = mutants_stored = 0
    for name, body, ctype in mutants(n_mutants, mutant_seed):
        s, h, b = upload(body, ctype)
        if s in (200, 201):
            mutants_stored += 1
            if s == 201:
                st, _, _ = conn.request("DELETE", "/v1/scenes/" + json.loads(b)["id"])
                check(st == 204, "%s: stored, then DELETE answered %d" % (name, st))
        else:
            error_of(s, h, b, name)
            mutants_refused += 1
        if tried % 50 == 0:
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
    log("MALFORMED INPUTS TRIED: %d (%d hand-made, %d truncations, %d random mutants of seed %d: "
        "%d refused, %d valid by chance) in %.1f s, every malformed one a 4xx JSON error" % (
            tried, named, tried - named - n_mutants, n_mutants, mutant_seed, mutants_refused,
            mutants_stored, took))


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
        view = doc["bufferViews"][doc["accessors"][0]["bufferView"]]
        for i in range(doc["accessors"][0]["count"]):
            struct.pack_into("<3f", binary, view["byteOffset"] + 12 * i, nan, nan, nan)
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


def read_exr_rgb(data):
    """The R, G, B floats of a scanline EXR (no or ZIP/ZIPS compression, HALF or FLOAT), as a
    list of (r, g, b), standard library only. Raises on anything else."""
    check(data[:4] == b"\x76\x2f\x31\x01", "not an EXR")
    at, attrs = 8, {}
    while data[at] != 0:
        name_end = data.index(b"\0", at)
        type_end = data.index(b"\0", name_end + 1)
        size = struct.unpack_from("<i", data, type_end + 1)[0]
        attrs[data[at:name_end].decode()] = data[type_end + 5:type_end + 5 + size]
        at = type_end + 5 + size
    at += 1
    channels, c = [], attrs["channels"]
    i = 0
    while c[i] != 0:
        e = c.index(b"\0", i)
        channels.append((c[i:e].decode(), struct.unpack_from("<i", c, e + 1)[0]))
        i = e + 17
    comp = attrs["compression"][0]
    check(comp in (0, 2, 3), "EXR compression %d not supported by this reader" % comp)
    x0, y0, x1, y1 = struct.unpack("<4i", attrs["dataWindow"])
    w, h = x1 - x0 + 1, y1 - y0 + 1
    lines_per = {0: 1, 2: 1, 3: 16}[comp]
    nchunks = (h + lines_per - 1) // lines_per
    offsets = struct.unpack_from("<%dQ" % nchunks, data, at)
    size_of = {1: 2, 2: 4}
    line_bytes = sum(w * size_of[t] for _, t in channels)
    values = {name: [] for name, _ in channels}
    for off in offsets:
        y, n = struct.unpack_from("<ii", data, off)
        raw = data[off + 8:off + 8 + n]
        lines = min(lines_per, y1 + 1 - y)
        if n < line_bytes * lines:
            import zlib
            t = bytearray(zlib.decompress(raw))
            for k in range(1, len(t)):
                t[k] = (t[k - 1] + t[k] - 128) & 0xFF
            half = (len(t) + 1) // 2
            raw = bytearray(len(t))
            raw[0::2], raw[1::2] = t[:half], t[half:]
        pos = 0
        for _ in range(lines):
            for name, typ in channels:
                fmt = "<%d%s" % (w, "e" if typ == 1 else "f")
                values[name].extend(struct.unpack_from(fmt, raw, pos))
                pos += w * size_of[typ]
    return list(zip(values["R"], values["G"], values["B"]))


EXTREMES = ["zero-area x4000", "area 1e-30 x1000", "NaN positions", "Inf positions",
            "-Inf positions", "1e19 positions", "3e38 positions", "all positions NaN",
            "emission 1e6", "emission 3e38", "emission 3.4e38", "emission NaN in the factor",
            "emission 1e39 (overflows float)", "emission 3e38 x factor 10"]
# Cases known to render wrong; empty since core refuses emission above 1e30 (the 3e38 cases now
# get a 422 instead of sums that overflowed to Inf).
KNOWN_WRONG = set()
METHODS = {"pbgi": dict(SMALL, aovs=False), "pathtrace": {"method": "pathtrace", "aovs": False}}


def render_exr(d, conn, sid, method, what):
    """Renders scene sid at 16x16; returns (job, pixels) or (job, None) when the job failed."""
    body = json.dumps({"scene": sid, "width": 16, "height": 16, "settings": METHODS[method],
                       "outputs": ["exr", "png"]}).encode()
    s, h, jb = conn.request("POST", "/v1/jobs", body, {"Content-Type": "application/json"})
    check(s == 202, "%s: submit answered %d %r" % (what, s, jb[:300]))
    j = d.wait_job(json.loads(jb)["id"], timeout=60)
    check(j["state"] in ("completed", "failed"), "%s: %s" % (what, j))
    if j["state"] == "failed":
        e = j["error"]
        check(e and e.get("code") and e.get("message"),
              "%s failed without a reason: %s" % (what, e))
        return j, None
    s, _, png = conn.request("GET", "/v1/jobs/%s/output.png" % j["id"])
    check(s == 200 and png.startswith(PNG_MAGIC), "%s: output.png %d" % (what, s))
    s, _, exr = conn.request("GET", "/v1/jobs/%s/output.exr" % j["id"])
    check(s == 200, "%s: output.exr %d" % (what, s))
    return j, read_exr_rgb(exr)


def mean_lum(px):
    return sum(sum(p) for p in px) / (3.0 * len(px))


@test
def test_geometry(make, source):
    """Degenerate and non-finite geometry and emission over HTTP. Each scene is a 4xx at upload,
    or renders (PBGI and the path tracer) to a PNG and an EXR whose pixels are all finite and
    consistent with the plain box: junk geometry leaves the mean within 10%, emission E scales it
    by E/8 within 2% (the encoder replaces NaN/Inf by 0, which this catches). Never a 5xx."""
    d = make(["--workers", "1"]).start()
    conn = Conn(d.port)
    s, h, b = conn.request("POST", "/v1/scenes", scenes.box_glb(),
                           {"Content-Type": "model/gltf-binary"})
    check(s in (200, 201), "box upload %d" % s)
    base_id = json.loads(b)["id"]
    base = {}
    for method in METHODS:
        j, px = render_exr(d, conn, base_id, method, "plain box/" + method)
        check(px is not None, "the plain box failed: %s" % j)
        base[method] = mean_lum(px)
    results, problems = [], []
    for kind in EXTREMES:
        glb = extreme_scene(kind)
        s, h, b = conn.request("POST", "/v1/scenes", glb, {"Content-Type": "model/gltf-binary"})
        check(s < 500, "%s: upload answered %d %r" % (kind, s, b[:300]))
        if s >= 400:
            e = error_of(s, h, b, kind)
            results.append("%-32s upload %d %s: %s (%s)" % (kind, s, e["code"], e["message"][:60],
                                                           e.get("where", "")))
            alive(conn, kind)
            continue
        info = json.loads(b)
        for method in METHODS:
            what = "%s/%s" % (kind, method)
            j, px = render_exr(d, conn, info["id"], method, what)
            if px is None:
                results.append("%-32s %s job failed: %s" % (kind, method, j["error"]))
                continue
            finite = all(v == v and abs(v) != float("inf") for p in px for v in p)
            m = mean_lum(px)
            if kind.startswith("emission "):
                want = base[method] * float(kind.split()[1]) / 8.0
            else:
                want = base[method]
            ratio = m / want if want else float("nan")
            tol = 0.02 if kind.startswith("emission ") else 0.10
            ok = finite and abs(ratio - 1) <= tol
            results.append("%-32s %s completed: triangles %s dropped %s, mean %.4g (expected "
                           "%.4g)%s" % (kind, method, info.get("triangles"),
                                        info.get("dropped_degenerate"), m, want,
                                        "" if ok else "  <-- WRONG"))
            if not ok and kind in KNOWN_WRONG:
                results[-1] += " (KNOWN: overflow to Inf written as 0)"
            elif ok and kind in KNOWN_WRONG:
                results[-1] += " (known issue fixed: take it out of KNOWN_WRONG)"
            elif not ok:
                problems.append("%s: mean %.6g, expected %.6g, finite %s" % (what, m, want, finite))
        alive(conn, kind)
    for line in results:
        log("  " + line)
    check(not problems, "renders that are not finite or not consistent:\n  " +
          "\n  ".join(problems))
    log("GEOMETRY EXTREMES TRIED: %d, no 5xx, every image finite and consistent (known wrong: %s)"
        % (len(EXTREMES), ", ".join(sorted(KNOWN_WRONG))))


# --------------------------------------------------------------------------------------------
def env_int(name, default):
    return int(os.environ.get(name, default))


def tiny_job(sid, **kw):
    body = {"scene": sid, "width": 8, "height": 8, "settings": dict(TINY), "outputs": ["png"]}
    body.update(kw)
    return json.dumps(body).encode()


def wait_all(d, ids, timeout):
    """Polls until every job in ids is terminal; returns {id: job}."""
    conn, done, deadline = Conn(d.port), {}, time.time() + scaled(timeout)
    pending = set(ids)
    while pending and time.time() < deadline:
        for jid in list(pending):
            s, _, b = conn.request("GET", "/v1/jobs/" + jid)
            check(s == 200, "GET job %s: %d %r" % (jid, s, b[:200]))
            j = json.loads(b)
            if j["state"] in ("completed", "failed", "canceled"):
                done[jid] = j
                pending.discard(jid)
        if pending:
            time.sleep(0.25)
    conn.close()
    check(not pending, "%d accepted jobs never finished (e.g. %s)" % (len(pending),
                                                                      sorted(pending)[:3]))
    return done


@test
def test_overload(make, source):
    """N job submissions, P at a time, each on its own connection, against --max-queue Q
    (HARDENING_N/P/QUEUE, default 300/60/16; bench/overload.sh runs 1000/200). Every answer is 202
    or 429/503 with Retry-After and a JSON error; every 202 is a distinct job that completes; the
    jobs listed equal the 202s; /livez answers within 3 s throughout; fds and RSS come back."""
    n, p = env_int("HARDENING_N", 300), env_int("HARDENING_P", 60)
    q = env_int("HARDENING_QUEUE", 16)
    d = make(["--workers", "1", "--max-queue", str(q)]).start()
    conn = Conn(d.port)
    s, _, b = conn.request("POST", "/v1/scenes", scenes.box_glb(),
                           {"Content-Type": "model/gltf-binary"})
    check(s == 201, "upload %d" % s)
    sid = json.loads(b)["id"]
    warm = json.loads(conn.request("POST", "/v1/jobs", tiny_job(sid),
                                   {"Content-Type": "application/json"})[2])["id"]
    wait_all(d, [warm], 60)
    conn.close()
    time.sleep(0.5)
    base = proc_usage(d.proc.pid)

    stop = threading.Event()
    livez = []

    def probe():
        c = Conn(d.port, timeout=10)
        while not stop.is_set():
            t = time.time()
            st = c.request("GET", "/livez", headers={"Connection": "close"})[0]
            livez.append((st, time.time() - t))
            time.sleep(0.05)

    def submit(i):
        c = Conn(d.port, timeout=30)
        try:
            # The key makes a retried submission (a reset connection) safe.
            st, h, body = c.request("POST", "/v1/jobs", tiny_job(sid), {
                "Content-Type": "application/json", "Connection": "close",
                "Idempotency-Key": "overload-%d" % i})
        finally:
            c.close()
        if st == 202:
            return st, json.loads(body)["id"]
        e = error_of(st, h, body, "submission %d" % i) if st < 500 else None
        check(st in (429, 503), "submission %d: %d %r" % (i, st, body[:300]))
        if e is None:
            e = json.loads(body)["error"]
        check(int(h.get("retry-after", "0")) > 0, "%d without Retry-After" % st)
        return st, e["code"]

    prober = threading.Thread(target=probe)
    prober.start()
    t0 = time.time()
    try:
        with concurrent.futures.ThreadPoolExecutor(max_workers=p) as ex:
            answers = list(ex.map(submit, range(n)))
    finally:
        stop.set()
        prober.join()
    storm = time.time() - t0
    counts = {}
    for st, _ in answers:
        counts[st] = counts.get(st, 0) + 1
    accepted = [x for st, x in answers if st == 202]
    check(len(set(accepted)) == len(accepted), "duplicate job ids among the 202s")
    check(accepted and counts.get(429, 0) + counts.get(503, 0) > 0,
          "expected both 202s and 429/503s: %s" % counts)
    bad_livez = [x for x in livez if x[0] != 200 or x[1] > 3.0]
    worst = max(t for _, t in livez) if livez else 0
    check(livez and not bad_livez, "/livez failed or slow during the storm: %s" % bad_livez[:5])
    done = wait_all(d, accepted, timeout=60 + 0.5 * len(accepted))
    states = {}
    for j in done.values():
        states[j["state"]] = states.get(j["state"], 0) + 1
    check(states == {"completed": len(accepted)}, "accepted jobs did not all complete: %s" % states)
    c = Conn(d.port)
    listed = [j["id"] for j in json.loads(c.request("GET", "/v1/jobs?limit=1000")[2])["jobs"]]
    c.close()
    if len(accepted) + 1 <= 1000:
        check(len(listed) == len(set(listed)) and set(listed) == set(accepted) | {warm},
              "jobs listed (%d) != 202s (%d) + the warm-up job" % (len(listed), len(accepted)))
    time.sleep(5.5)  # past the keep-alive timeout, so idle connections are gone
    check_near_baseline(d, base, "after the storm")
    check(d.get("/livez").status == 200, "daemon died")
    log("OVERLOAD: %d submissions, %d in parallel, --max-queue %d: %d x 202, %d x 429, %d x 503 "
        "in %.1f s; all %d accepted jobs completed, no duplicate ids; /livez %d probes, worst "
        "%.0f ms" % (n, p, q, counts.get(202, 0), counts.get(429, 0), counts.get(503, 0), storm,
                     len(accepted), len(livez), worst * 1000))



# --------------------------------------------------------------------------------------------
def list_all_jobs(port):
    """Every job the daemon knows, following the list's `next` links: {id: job view}. (A page of
    1,000 views is 1.5 MB, over a second on a loaded machine: a long timeout.)"""
    c, out, path = Conn(port, timeout=300), {}, "/v1/jobs?limit=1000"
    while path:
        st, _, b = c.request("GET", path)
        check(st == 200, "GET %s: %d %r" % (path, st, b[:200]))
        page = json.loads(b)
        out.update((j["id"], j) for j in page["jobs"])
        path = page["next"]
    c.close()
    return out


def runs_in_logs(d):
    """From every log this daemon wrote, in order: {job id: [("running"|"completed", attempt)]}
    (a line cut off by kill -9 is missing here, never invented)."""
    runs = {}
    pattern = re.compile(r"job ([0-9a-f]{32}) (running \(attempt (\d+)\)|completed in)")
    for i in range(1, d.starts + 1):
        with open(os.path.join(d.dir, "log.%d" % i), errors="replace") as f:
            for line in f:
                m = pattern.search(line)
                if m:
                    what = "running" if m.group(3) else "completed"
                    runs.setdefault(m.group(1), []).append((what, int(m.group(3) or 0)))
    return runs


@test
def test_crash(make, source):
    """kill -9 at random moments (HARDENING_CYCLES, default 3; bench/crash_loop.sh runs 200) while
    a client keeps submitting and renders run, then restart. No job lost: every job that got a 202
    is still known after each restart and ends completed; outputs finished before a kill still
    download intact. No job twice: each submission carries an Idempotency-Key and one cut off
    unanswered by the kill is sent again after the restart, so the daemon ends with exactly one
    job per key; a job recorded completed is never run again (its attempt stays, and its log
    shows one completion and no run after it). (--max-attempts is raised so a job killed
    repeatedly keeps its runs; server.crash_loop tests the failed-after-3 path.)"""
    cycles = env_int("HARDENING_CYCLES", 3)
    seed = env_int("HARDENING_SEED", int(time.time()))
    rng = random.Random(seed)
    d = make(["--workers", "1", "--max-attempts", "100"]).start()
    c = Conn(d.port)
    s, _, b = c.request("POST", "/v1/scenes", scenes.box_glb(),
                        {"Content-Type": "model/gltf-binary"})
    check(s == 201, "upload %d" % s)
    sid = json.loads(b)["id"]
    c.close()
    # key -> job id (answered), key -> body (cut off unanswered, resent after the restart)
    by_key, unanswered, kills_running, busy = {}, {}, 0, 0
    seen_completed, outputs, replayed_after_kill, resent, failures = {}, {}, 0, 0, []
    lock = threading.Lock()

    # HARDENING_TINY=1 (bench/crash_loop.sh): 8-16 pixel direct-only renders, so hundreds of
    # cycles' jobs drain in minutes on a loaded machine; kills still land mid-render.
    tiny = env_int("HARDENING_TINY", 0)
    sizes, settings = ((8, 12, 16), TINY) if tiny else ((16, 24, 32, 48, 64), SMALL)

    def job_body():
        size = rng.choice(sizes)
        return json.dumps({"scene": sid, "width": size, "height": size, "settings": settings,
                           "outputs": ["png"], "camera": rng.choice((0, 1))}).encode()

    def submit(port, key, body, timeout=5):
        k = Conn(port, timeout=timeout)
        try:
            return k.request("POST", "/v1/jobs", body, {
                "Content-Type": "application/json", "Connection": "close",
                "Idempotency-Key": key})
        finally:
            k.close()

    def submitter(stop, port, cycle):
        nonlocal busy
        i = 0
        while not stop.is_set():
            i += 1
            key, body = "crash-%d-%d" % (cycle, i), job_body()
            try:
                st, _, jb = submit(port, key, body)
            except TestFailure:
                st, jb = None, b""
            with lock:
                if st is None:
                    unanswered[key] = body  # killed mid-request: resent after the restart
                elif st in (202, 200):  # 200: Conn's own retry replayed a lost answer
                    by_key[key] = json.loads(jb)["id"]
                else:
                    busy += 1
                    if st not in (429, 503):
                        failures.append("%s answered %d %r" % (key, st, jb[:200]))
            time.sleep(rng.uniform(0.02, 0.3))

    for cycle in range(cycles):
        stop = threading.Event()
        t = threading.Thread(target=submitter, args=(stop, d.port, cycle))
        t.start()
        time.sleep(rng.uniform(0.3, 2.0))
        c = Conn(d.port, timeout=60)
        running = json.loads(c.request("GET", "/v1/jobs?state=running")[2])["jobs"]
        for j in json.loads(c.request("GET", "/v1/jobs?state=completed&limit=200")[2])["jobs"]:
            seen_completed.setdefault(j["id"], j["attempt"])
            if j["id"] not in outputs and len(outputs) < 20:
                st, _, png = c.request("GET", "/v1/jobs/%s/output.png" % j["id"])
                if st == 200:
                    outputs[j["id"]] = sha256(png)
        c.close()
        kills_running += bool(running)
        d.kill9()  # mid-render when `running`, and likely mid-submission
        stop.set()
        t.join()
        d.start()
        with lock:
            resend = dict(unanswered)
            unanswered.clear()
        for key, body in resend.items():
            st, h, jb = submit(d.port, key, body, timeout=15)
            check(st in (200, 202), "cycle %d: resent %s answered %d %r" % (cycle, key, st,
                                                                           jb[:200]))
            # 200 + Idempotent-Replayed: the kill cut off the answer, not the recording.
            replayed_after_kill += st == 200
            resent += 1
            by_key[key] = json.loads(jb)["id"]
        # Every accepted job is still known: all of them every 20th cycle and at the end (one
        # listing), those of this cycle and 20 older ones at random in between.
        if cycle % 20 == 19 or cycle == cycles - 1:
            known = list_all_jobs(d.port)
            lost = [(k, jid) for k, jid in by_key.items() if jid not in known]
        else:
            keys = [k for k in by_key if k.startswith("crash-%d-" % cycle)]
            keys += rng.sample(sorted(by_key), min(20, len(by_key)))
            c = Conn(d.port, timeout=60)
            lost = [(k, by_key[k]) for k in keys
                    if c.request("GET", "/v1/jobs/" + by_key[k])[0] != 200]
            c.close()
        check(not lost, "cycle %d: accepted jobs lost after kill -9: %s" % (cycle, lost[:5]))
        log("cycle %d: killed with %d running, %d accepted so far, %d resent" % (
            cycle, len(running), len(by_key), len(resend)))
    check(not failures, "submissions refused: %s" % failures[:5])
    accepted = sorted(set(by_key.values()))
    check(len(accepted) == len(by_key), "two keys answered with one job: %d keys, %d jobs" % (
        len(by_key), len(accepted)))
    done = wait_all(d, accepted, timeout=120 + 2 * len(accepted))
    bad = {jid: (j["state"], j["error"]) for jid, j in done.items() if j["state"] != "completed"}
    check(not bad, "accepted jobs that did not complete: %s" % bad)
    extra = sorted(set(list_all_jobs(d.port)) - set(accepted))
    check(not extra, "%d jobs the client never got an id for (a submission recorded twice?): %s"
          % (len(extra), extra[:5]))
    again = {jid: (a, done[jid]["attempt"]) for jid, a in seen_completed.items()
             if done[jid]["attempt"] != a}
    check(not again, "completed jobs run again after a restart (attempt then, now): %s" % again)
    twice = {}
    for jid, runs in runs_in_logs(d).items():
        completions = [i for i, (what, _) in enumerate(runs) if what == "completed"]
        if len(completions) > 1 or (completions and completions[0] != len(runs) - 1):
            twice[jid] = runs
    check(not twice, "jobs completed twice or run after completing (daemon logs): %s" % (
        list(twice.items())[:3]))
    c = Conn(d.port)
    for jid, digest in outputs.items():
        st, _, png = c.request("GET", "/v1/jobs/%s/output.png" % jid)
        check(st == 200 and sha256(png) == digest, "output of %s changed after kill -9" % jid)
    reruns = sum(1 for j in done.values() if j["attempt"] > 1)
    log("CRASH: %d kill -9/restart cycles (seed %d, %d mid-render), %d accepted jobs all "
        "completed, 0 lost, 0 run twice (%d re-run after a kill cut their render, %d completed "
        "before a kill kept their attempt), %d earlier outputs intact, %d submissions cut off "
        "and resent (%d had been recorded: answered 200 with the same job), %d x 429/503" % (
            cycles, seed, kills_running, len(accepted), reruns, len(seen_completed),
            len(outputs), resent, replayed_after_kill, busy))



# --------------------------------------------------------------------------------------------
def drop_download(port, path, after_bytes):
    """GETs path, reads about after_bytes of the answer, then resets the connection (RST)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=10)
    s.sendall(("GET %s HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n\r\n" % (path, port)).encode())
    got = 0
    while got < after_bytes:
        c = s.recv(min(1 << 16, after_bytes - got))
        if not c:
            break
        got += len(c)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    s.close()
    return got


@test
def test_dropped_download(make, source):
    """Clients that reset the connection halfway through a large EXR download, 32 of them, 16 at a
    time (as many as the HTTP threads): the threads are freed (/livez at once, fds back to
    baseline within 5 s) and the next full download has the same SHA-256."""
    d = make(["--workers", "1", "--threads", "2", "--http-threads", "16"]).start()
    c = Conn(d.port, timeout=60)
    s, _, b = c.request("POST", "/v1/scenes", scenes.box_glb(),
                        {"Content-Type": "model/gltf-binary"})
    sid = json.loads(b)["id"]
    size = env_int("HARDENING_DOWNLOAD_SIZE", 768)
    s, _, b = c.request("POST", "/v1/jobs", tiny_job(sid, width=size, height=size,
                                                      outputs=["exr"]),
                        {"Content-Type": "application/json"})
    check(s == 202, "submit %d %r" % (s, b[:200]))
    j = d.wait_job(json.loads(b)["id"], timeout=120)
    check(j["state"] == "completed", "big render: %s" % j)
    path = "/v1/jobs/%s/output.exr" % j["id"]
    s, h, whole = c.request("GET", path)
    check(s == 200 and len(whole) > 4 << 20, "expected a large EXR, got %d bytes" % len(whole))
    digest = sha256(whole)
    c.close()
    time.sleep(0.3)
    base = proc_usage(d.proc.pid)
    t0 = time.time()
    with concurrent.futures.ThreadPoolExecutor(max_workers=16) as ex:
        got = list(ex.map(lambda i: drop_download(d.port, path, len(whole) // 2), range(32)))
    check(all(g > 0 for g in got), "a dropped download got no bytes")
    t = time.time()
    check(d.get("/livez", timeout=5).status == 200, "/livez after the dropped downloads")
    livez_ms = (time.time() - t) * 1000
    deadline = time.time() + scaled(5)
    while time.time() < deadline and proc_usage(d.proc.pid)[0] > base[0] + 2:
        time.sleep(0.1)
    check_near_baseline(d, base, "after 32 dropped downloads", rss_slack_kib=64 * 1024)
    c = Conn(d.port, timeout=60)
    for _ in range(2):
        s, _, again = c.request("GET", path)
        check(s == 200 and sha256(again) == digest, "the next download differs (%d bytes)"
              % len(again))
    check(d.get("/livez").status == 200, "daemon died")
    log("DROPPED DOWNLOADS: 32 resets halfway through a %d-byte EXR in %.1f s; /livez %.0f ms "
        "after; next downloads intact (sha256 %s...)" % (len(whole), time.time() - t0, livez_ms,
                                                        digest[:12]))



# --------------------------------------------------------------------------------------------
def fnv1a64(data):
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def reseal(blob):
    """Recomputes a cloud file's payload size and checksum, so the corruption gets past them."""
    blob = bytearray(blob)
    struct.pack_into("<QQ", blob, 16, len(blob) - 32, fnv1a64(bytes(blob[32:])))
    return bytes(blob)


def cloud_fields(blob):
    """Offsets in a cloud file: (key length at, include_emission at, leaf at, count at)."""
    klen = struct.unpack_from("<I", blob, 32)[0]
    at = 36 + klen
    return 32, at, at + 1, at + 1 + 4 + 1 + 4


def cache_corruptions(pristine, key):
    _, _, leaf_at, count_at = cloud_fields(pristine)
    n = struct.unpack_from("<Q", pristine, count_at)[0]
    pos_at = count_at + 8

    def patched(at, fmt, *v):
        b = bytearray(pristine)
        struct.pack_into(fmt, b, at, *v)
        return bytes(b)

    flip = bytearray(pristine)
    flip[len(flip) // 3] ^= 0x01
    other_key = bytearray(pristine)
    other_key[36] ^= 0x01  # first character of the key string
    rng = random.Random(7)
    return [
        ("empty file", b""),
        ("31 bytes (short header)", pristine[:31]),
        ("truncated to half", pristine[:len(pristine) // 2]),
        ("last byte cut", pristine[:-1]),
        ("one bit flipped", bytes(flip)),
        ("bad magic", b"XBGICLD\0" + pristine[8:]),
        ("format version + 1", patched(8, "<I", struct.unpack_from("<I", pristine, 8)[0] + 1)),
        ("header payload size 2^63", patched(16, "<Q", 1 << 63)),
        ("1 byte appended", pristine + b"\0"),
        ("1 MiB appended", pristine + b"\0" * (1 << 20)),
        ("oversized, 1 MiB appended and resealed", reseal(pristine + b"\0" * (1 << 20))),
        ("surfel count 2^40, resealed", reseal(patched(count_at, "<Q", 1 << 40))),
        ("surfel count 2^32+1, resealed", reseal(patched(count_at, "<Q", (1 << 32) + 1))),
        ("surfel count n+1, resealed", reseal(patched(count_at, "<Q", n + 1))),
        ("NaN position, resealed", reseal(patched(pos_at, "<f", float("nan")))),
        ("leaf_size 0, resealed", reseal(patched(leaf_at, "<i", 0))),
        ("another key's file, resealed", reseal(bytes(other_key))),
        ("random bytes", bytes(rng.getrandbits(8) for _ in range(len(pristine)))),
    ]


@test
def test_cache_corruption(make, source):
    """Extends server.cache_hit (one flipped byte, one truncation): 21 kinds of bad point-cloud
    file (empty, short, truncated, bit flip, bad magic/version/size, oversized, counts of 2^40,
    NaN surfels and another key's file, the last ones with a valid checksum, random bytes, a 1 TiB
    sparse file, a symlink, a directory). --cache-bytes 1K keeps nothing in memory, so every job
    reads the file (as after a restart, which server.cache_hit does): each bad file is detected,
    set aside as *.corrupt, rebuilt, and the image is bit-identical to the first render."""
    d = make(["--workers", "1", "--cache-disk-bytes", "64M", "--cache-bytes", "1K"]).start()
    c = Conn(d.port)
    s, _, b = c.request("POST", "/v1/scenes", scenes.box_glb(),
                        {"Content-Type": "model/gltf-binary"})
    sid = json.loads(b)["id"]
    job = json.dumps({"scene": sid, "width": 24, "height": 24, "settings": SMALL,
                      "outputs": ["png"]}).encode()

    def render():
        conn = Conn(d.port)
        st, _, jb = conn.request("POST", "/v1/jobs", job, {"Content-Type": "application/json"})
        check(st == 202, "submit %d %r" % (st, jb[:200]))
        j = d.wait_job(json.loads(jb)["id"], timeout=60)
        check(j["state"] == "completed", "render with a bad cache file: %s" % j)
        st, _, png = conn.request("GET", "/v1/jobs/%s/output.png" % j["id"])
        conn.close()
        check(st == 200, "output %d" % st)
        return j, sha256(png)

    first, ref = render()
    c.close()
    key = first["cache"]["key"]
    path = os.path.join(d.data, "cache", key + ".pbpc")
    with open(path, "rb") as f:
        pristine = f.read()
    cases = cache_corruptions(pristine, key)
    cases += [("1 TiB sparse file", "sparse"), ("symlink to /etc/passwd", "symlink"),
              ("a directory", "dir")]
    again, digest = render()
    check(again["cache"]["point_cloud"] == "hit" and again["cache"].get("source") == "disk"
          and digest == ref, "the pristine file was not read from disk: %s" % again["cache"])
    for count, (name, blob) in enumerate(cases, 1):
        for p in (path, path + ".corrupt"):
            if os.path.islink(p) or os.path.isfile(p):
                os.remove(p)
            elif os.path.isdir(p):
                os.rmdir(p)
        if blob == "sparse":
            with open(path, "wb") as f:
                f.write(pristine[:32])
                f.truncate(1 << 40)
        elif blob == "symlink":
            os.symlink("/etc/passwd", path)
        elif blob == "dir":
            os.mkdir(path)
        else:
            with open(path, "wb") as f:
                f.write(blob)
        t0 = time.time()
        j, digest = render()
        took = time.time() - t0
        check(j["cache"]["point_cloud"] == "miss", "%s: the bad file was used: %s" % (name,
                                                                                j["cache"]))
        check(digest == ref, "%s: the rebuilt image differs" % name)
        check(os.path.lexists(path + ".corrupt"), "%s: not set aside as .corrupt" % name)
        check(os.path.isfile(path) and not os.path.islink(path), "%s: not rebuilt" % name)
        with open(path, "rb") as f:
            check(f.read(8) == pristine[:8], "%s: the rebuilt file is not a cloud file" % name)
        corrupt = d.get("/v1/cache").json()["corrupt_files"]
        check(corrupt == count, "%s: corrupt_files %d, expected %d" % (name, corrupt, count))
        check(took < 30, "%s: took %.1f s" % (name, took))
        log("  %-40s set aside and rebuilt in %.2f s" % (name, took))
    check(d.get("/livez").status == 200, "daemon died")
    check(os.path.realpath("/etc/passwd") and os.path.isfile("/etc/passwd"), "/etc/passwd")
    log("CACHE CORRUPTION: %d bad cloud files, each detected, set aside and rebuilt" % len(cases))


if __name__ == "__main__":
    main(TESTS)
