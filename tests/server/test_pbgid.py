#!/usr/bin/env python3
"""Integration tests of pbgid: a real daemon on 127.0.0.1 with a free port and a temporary data
folder, driven with curl. Each test is one CTest test (`server.NAME`); run one by hand with
  python3 tests/server/test_pbgid.py --pbgid build/server/pbgid --source . NAME
Renders are tiny (32x32 to 128x128, 3000 surfels, one thread) so the suite stays short."""
import glob
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scenes  # noqa: E402
from harness import (Skip, check, log, main, parse_raw, raw_request, raw_request_on,  # noqa: E402
                     scaled, sha256)

SMALL = {"surfel_count": 3000}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
EXR_MAGIC = b"\x76\x2f\x31\x01"
TESTS = {}


def test(fn):
    TESTS[fn.__name__[5:]] = fn
    return fn


def upload_box(d, fmt="glb"):
    data = scenes.box_glb() if fmt == "glb" else scenes.box_gltf()
    ctype = "model/gltf-binary" if fmt == "glb" else "model/gltf+json"
    r = d.upload(data, ctype)
    check(r.status in (200, 201), "upload: %r" % r)
    return r.json()["id"]


def slow_job(d, sid, size=128, **kw):
    """A job that renders for a few seconds at one thread."""
    return d.submit(sid, width=size, height=size, settings=dict(SMALL), **kw)


def check_error(r, status, code=None):
    check(r.status == status, "expected %d, got %r" % (status, r))
    check(r.header("content-type", "").startswith("application/json"),
          "error body is not JSON: %r" % r.headers)
    body = r.json()
    check("error" in body and "code" in body["error"] and "message" in body["error"],
          "error body lacks error.code/message: %r" % body)
    if code:
        check(body["error"]["code"] == code, "expected code %s, got %s" % (code, body))
    check(b"Traceback" not in r.body and b"what()" not in r.body, "internals leaked")
    return body["error"]


# --------------------------------------------------------------------------------------------
@test
def test_upload(make, source):
    d = make().start()
    glb = scenes.box_glb()
    r = d.upload(glb)
    check(r.status == 201, "first upload: %r" % r)
    info = r.json()
    check(info["id"] == sha256(glb), "id is not the SHA-256 of the body")
    check(r.header("location") == "/v1/scenes/" + info["id"], "Location: %r" % r.headers)
    for key in ("triangles", "lights", "emitters", "cameras", "bounds", "warnings"):
        check(key in info, "scene answer lacks %s" % key)
    check(info["triangles"] == 22 and info["cameras"] == 2 and info["emitters"] == 2, str(info))
    r2 = d.upload(glb)
    check(r2.status == 200 and r2.json() == info, "re-upload must be 200 with the same body")

    gl = scenes.box_gltf()
    r3 = d.upload(gl, "model/gltf+json")
    check(r3.status == 201 and r3.json()["id"] == sha256(gl), "gltf+json upload: %r" % r3)
    check(d.get("/v1/scenes/" + info["id"]).json() == info, "GET scene")
    h = d.curl("/v1/scenes/" + info["id"], method="HEAD")
    check(h.status == 200 and h.body == b"", "HEAD scene: %r" % h)
    check(d.curl("/v1/scenes/" + "0" * 64, method="HEAD").status == 404, "HEAD unknown scene")
    ids = [s["id"] for s in d.get("/v1/scenes").json()["scenes"]]
    check(sorted(ids) == sorted([info["id"], sha256(gl)]), "list: %s" % ids)
    check(d.curl("/v1/scenes/" + sha256(gl), method="DELETE").status == 204, "DELETE")
    check_error(d.get("/v1/scenes/" + sha256(gl)), 404, "not_found")
    check_error(d.curl("/v1/scenes/" + sha256(gl), method="DELETE"), 404, "not_found")
    # The stored file survives a restart under its hash.
    d.stop()
    d.start()
    check(d.get("/v1/scenes/" + info["id"]).json() == info, "scene after restart")
    check(os.path.exists(os.path.join(d.data, "scenes", info["id"] + ".glb")), "scene file")


@test
def test_job_states(make, source):
    d = make(["--workers", "1"]).start()
    sid = upload_box(d)
    blocker = slow_job(d, sid, size=64)
    job = d.submit(sid, width=32, height=32, camera=1, settings=SMALL, outputs=["exr", "png"])
    check(job["state"] == "queued", "second job should wait: %s" % job["state"])
    r = d.post_json("/v1/jobs", {"scene": sid, "width": 32, "height": 32, "settings": SMALL})
    check(r.status == 202 and r.header("location", "").startswith("/v1/jobs/"), "Location: %r" % r)
    for k in ("id", "scene", "state", "phase", "progress", "attempt", "cache", "timings_ms",
              "error"):
        check(k in job, "job lacks %s" % k)
    check_error(d.get("/v1/jobs/%s/output.png" % job["id"]), 409, "not_completed")

    # Follow the second job's server-sent events while it goes through its states.
    events_file = os.path.join(d.dir, "events")
    sse = subprocess.Popen(["curl", "-sN", "--max-time", str(scaled(60)), "-o", events_file,
                            d.url("/v1/jobs/%s/events" % job["id"])])
    seen_states, seen_phases = [], []
    deadline = time.time() + scaled(60)
    while time.time() < deadline:
        j = d.job(job["id"])
        if not seen_states or seen_states[-1] != j["state"]:
            seen_states.append(j["state"])
        if j["phase"] and (not seen_phases or seen_phases[-1] != j["phase"]):
            seen_phases.append(j["phase"])
        if j["state"] == "completed":
            break
        time.sleep(0.01)
    sse.wait(scaled(30))
    log("states seen:", seen_states, "phases seen:", seen_phases)
    check(seen_states[0] == "queued" and seen_states[-1] == "completed", str(seen_states))
    check("running" in seen_states, "never saw running: %s" % seen_states)
    j = d.job(job["id"])
    check(j["progress"] == 1.0 and j["attempt"] == 1 and j["error"] is None, str(j))
    check(j["phases"][0] == "loading" and j["phases"][-2:] == ["gathering", "encoding"],
          "phases: %s" % j["phases"])
    for k in ("queued", "bake", "gather", "encode", "total"):
        check(isinstance(j["timings_ms"].get(k), (int, float)), "timings_ms.%s" % k)
    events = open(events_file).read()
    check("event: progress" in events and "event: completed" in events, "SSE: %s" % events[:500])
    for block in events.strip().split("\n\n"):
        data = [line[6:] for line in block.split("\n") if line.startswith("data: ")]
        if data:
            json.loads(data[0])  # every event carries JSON

    png = d.get("/v1/jobs/%s/output.png" % job["id"])
    check(png.status == 200 and png.body.startswith(PNG_MAGIC), "PNG: %r" % png.headers)
    check(png.header("content-type") == "image/png", "PNG content type")
    w, h = struct.unpack(">II", png.body[16:24])
    check((w, h) == (32, 32), "PNG size %dx%d" % (w, h))
    exr = d.get("/v1/jobs/%s/output.exr" % job["id"])
    check(exr.status == 200 and exr.body.startswith(EXR_MAGIC), "EXR magic")
    for aov in (b"direct.R", b"indirect.R", b"albedo.R", b"normal.X", b"depth.Z"):
        check(aov in exr.body[:4096], "EXR lacks the %s AOV channel" % aov.decode())
    listed = [x["id"] for x in d.get("/v1/jobs?state=completed").json()["jobs"]]
    check(job["id"] in listed, "GET /v1/jobs?state=completed")
    d.wait_job(blocker["id"])


@test
def test_cache_hit(make, source):
    d = make(["--workers", "1"]).start()
    sid = upload_box(d)
    first = d.wait_job(d.submit(sid, width=32, height=32, camera=0, settings=SMALL)["id"])
    check(first["cache"]["point_cloud"] == "miss", "first job: %s" % first["cache"])
    check("baking" in first["phases"] and first["timings_ms"]["bake"] > 0, str(first))
    second = d.wait_job(d.submit(sid, width=48, height=40, camera=1, settings=SMALL)["id"])
    t = second["timings_ms"]
    log("miss timings_ms:", first["timings_ms"])
    log("hit timings_ms: ", t)
    check(second["state"] == "completed", str(second))
    check(second["cache"]["point_cloud"] == "hit", "second camera: %s" % second["cache"])
    check("baking" not in second["phases"], "phase baking on a hit: %s" % second["phases"])
    check(t["bake"] == 0, "bake time on a hit: %s" % t)
    check(t["total"] <= t["load"] + t["gather"] + t["encode"] + 50, "total is not gather+encode")
    # Gather settings are not part of the key; surfel settings are.
    gather_only = {"surfel_count": 3000, "max_solid_angle": 0.05, "microbuffer_res": 6}
    third = d.wait_job(d.submit(sid, width=32, height=32, settings=gather_only)["id"])
    check(third["cache"]["point_cloud"] == "hit", "gather settings invalidated the cache")
    other = d.wait_job(d.submit(sid, width=32, height=32, settings={"surfel_count": 2000})["id"])
    check(other["cache"]["point_cloud"] == "miss", "surfel_count must change the key")
    c = d.get("/v1/cache").json()
    check(c["misses"] == 2 and c["hits"] == 2 and c["entries"] == 2, "cache: %s" % c)
    check(c["disk_entries"] == 2 and c["bytes"] > 0, "cache on disk: %s" % c)
    png1 = d.get("/v1/jobs/%s/output.png" % first["id"]).body

    # A restart reuses the file on disk, and the image is the same bit for bit.
    d.stop()
    d.start()
    again = d.wait_job(d.submit(sid, width=32, height=32, camera=0, settings=SMALL)["id"])
    # Same keys; the lit cloud came from disk, so the geometry level was not consulted.
    expected = {k: v for k, v in first["cache"].items() if k != "geometry_source"}
    expected.update(point_cloud="hit", source="disk", geometry="not_needed")
    check(again["cache"] == expected, "after restart: %s" % again["cache"])
    check(again["timings_ms"]["bake"] == 0, "no bake after restart")
    check(d.get("/v1/jobs/%s/output.png" % again["id"]).body == png1, "disk cloud differs")
    check(d.get("/v1/jobs/%s/output.png" % first["id"]).body == png1, "old output after restart")

    # A flipped byte is caught by the checksum: set aside, rebaked, same image.
    path = os.path.join(d.data, "cache", first["cache"]["key"] + ".pbpc")
    d.stop()
    with open(path, "r+b") as f:
        f.seek(os.path.getsize(path) // 2)
        b = f.read(1)
        f.seek(-1, 1)
        f.write(bytes([b[0] ^ 0x40]))
    d.start()
    rebaked = d.wait_job(d.submit(sid, width=32, height=32, camera=0, settings=SMALL)["id"])
    check(rebaked["cache"]["point_cloud"] == "miss", "corrupt file was used: %s" % rebaked)
    check(os.path.exists(path + ".corrupt") and os.path.exists(path), "not set aside and rebuilt")
    check(d.get("/v1/cache").json()["corrupt_files"] == 1, "corrupt count")
    check(d.get("/v1/jobs/%s/output.png" % rebaked["id"]).body == png1, "rebaked image differs")
    # A truncated file too.
    d.stop()
    with open(path, "r+b") as f:
        f.truncate(os.path.getsize(path) - 100)
    d.start()
    rebaked = d.wait_job(d.submit(sid, width=32, height=32, camera=0, settings=SMALL)["id"])
    check(rebaked["cache"]["point_cloud"] == "miss", "truncated file was used")
    # DELETE /v1/cache empties both levels.
    c = d.curl("/v1/cache", method="DELETE").json()
    check(c["entries"] == 0 and c["disk_entries"] == 0, "DELETE /v1/cache: %s" % c)
    check(not glob.glob(os.path.join(d.data, "cache", "*.pbpc")), "cache files left")


@test
def test_single_flight(make, source):
    d = make(["--workers", "2"]).start()
    sid = upload_box(d)
    settings = {"surfel_count": 20000}
    a = d.submit(sid, width=16, height=16, camera=0, settings=settings)
    b = d.submit(sid, width=16, height=16, camera=1, settings=settings)
    ja, jb = d.wait_job(a["id"]), d.wait_job(b["id"])
    check(ja["state"] == jb["state"] == "completed", "%s %s" % (ja["state"], jb["state"]))
    c = d.get("/v1/cache").json()
    log("cache after two concurrent jobs:", c, ja["cache"], jb["cache"])
    check(c["bakes"] == 1, "two jobs of one scene baked %d times" % c["bakes"])
    check(sorted([ja["cache"]["point_cloud"], jb["cache"]["point_cloud"]]) == ["hit", "miss"],
          "one bakes, one shares")


@test
def test_cancel(make, source):
    d = make(["--workers", "1"]).start()
    sid = upload_box(d)
    running = slow_job(d, sid, size=160)
    queued = d.submit(sid, width=32, height=32, settings=SMALL)
    d.wait_phase(running["id"], "gathering")
    time.sleep(0.3)
    t0 = time.time()
    r = d.curl("/v1/jobs/%s/cancel" % running["id"], method="POST")
    check(r.status == 200, "cancel: %r" % r)
    j = d.wait_job(running["id"], timeout=10)
    took = time.time() - t0
    log("running job canceled in %.2f s" % took)
    check(j["state"] == "canceled", "state after cancel: %s" % j["state"])
    # Core polls the cancel token per work item, so the bound is a few items' time, which a
    # slower build (TSan) stretches like the rest.
    check(took < scaled(5), "cancel took %.1f s" % took)
    check(j["error"]["code"] == "canceled", str(j["error"]))
    check_error(d.get("/v1/jobs/%s/output.png" % running["id"]), 409, "not_completed")
    # The queued job then runs; canceling a finished job is a conflict.
    done = d.wait_job(queued["id"])
    check(done["state"] == "completed", "queued job after cancel")
    check_error(d.curl("/v1/jobs/%s/cancel" % done["id"], method="POST"), 409, "conflict")
    # Canceling a queued job is immediate.
    blocker = slow_job(d, sid, size=96)
    waiting = d.submit(sid, width=32, height=32, settings=SMALL)
    r = d.curl("/v1/jobs/%s/cancel" % waiting["id"], method="POST")
    check(r.status == 200 and r.json()["state"] == "canceled", "cancel queued: %r" % r)
    d.curl("/v1/jobs/%s/cancel" % blocker["id"], method="POST")


@test
def test_priority(make, source):
    d = make(["--workers", "1"]).start()
    sid = upload_box(d)
    blocker = slow_job(d, sid, size=112)
    d.wait_phase(blocker["id"], "gathering")
    small = dict(width=16, height=16, settings=SMALL)
    low = d.submit(sid, priority=10, **small)
    high = d.submit(sid, priority=90, **small)
    mid = d.submit(sid, priority=50, **small)
    bumped = d.submit(sid, priority=5, **small)
    r = d.curl("/v1/jobs/" + bumped["id"], method="PATCH", data='{"priority": 100}',
               content_type="application/json")
    check(r.status == 200 and r.json()["priority"] == 100, "PATCH: %r" % r)
    jobs = [d.wait_job(j["id"]) for j in (low, high, mid, bumped)]
    order = [j["id"] for j in sorted(jobs, key=lambda j: j["started_ms"])]
    expect = [bumped["id"], high["id"], mid["id"], low["id"]]
    check(order == expect, "run order %s, expected %s" % (order, expect))
    check_error(d.curl("/v1/jobs/" + low["id"], method="PATCH", data='{"priority": 1}',
                       content_type="application/json"), 409, "conflict")


@test
def test_render(make, source):
    d = make().start()
    glb = scenes.box_glb()
    q = "/v1/render?width=32&height=32&camera=0&format=png&bounces=1&preset=draft&surfel_count=3000"
    r = d.curl(q, method="POST", data=glb, content_type="model/gltf-binary")
    check(r.status == 200 and r.body.startswith(PNG_MAGIC), "render: %r" % r)
    check(r.header("x-pbgi-scene") == sha256(glb), "X-Pbgi-Scene")
    check(re.fullmatch(r"[0-9a-f]{32}", r.header("x-pbgi-job", "")), "X-Pbgi-Job")
    check(r.header("x-pbgi-cache") == "miss", "first render is a miss")
    r2 = d.curl(q.replace("camera=0", "camera=1"), method="POST", data=glb,
                content_type="model/gltf-binary")
    check(r2.status == 200 and r2.header("x-pbgi-cache") == "hit", "second camera: %r" % r2.headers)
    job = d.job(r2.header("x-pbgi-job"))
    check(job["state"] == "completed" and job["timings_ms"]["bake"] == 0, "render job: %s" % job)
    r3 = d.curl(q.replace("format=png", "format=exr"), method="POST", data=glb,
                content_type="model/gltf-binary")
    check(r3.status == 200 and r3.body.startswith(EXR_MAGIC), "EXR render")
    check_error(d.curl("/v1/render?width=32&height=32&nonsense=1", method="POST", data=glb,
                       content_type="model/gltf-binary"), 400, "invalid_settings")
    # The repository's Cornell box, as in the README's quick start.
    cornell = os.path.join(source, "examples", "cornell.gltf")
    if os.path.exists(cornell):
        with open(cornell, "rb") as f:
            r4 = d.curl("/v1/render?width=32&height=32&format=png&surfel_count=3000",
                        method="POST", data=f.read(), content_type="model/gltf+json")
        check(r4.status == 200 and r4.body.startswith(PNG_MAGIC), "cornell: %r" % r4)


def harness_client():
    """The pbgi client under test (--client); the test is skipped without one."""
    import harness
    if not harness.CLIENT:
        raise Skip("no pbgi client given (--client)")
    return harness.CLIENT


@test
def test_settings_view(make, source):
    """A job's settings are the canonical typed form, the same by /v1/jobs and /v1/render."""
    d = make().start()
    glb = scenes.box_glb()
    query = "bounces=0&spp=2&preset=draft&max_solid_angle=0.25&cluster_sh=off&method=pbgi"
    r = d.curl("/v1/render?width=8&height=8&format=png&" + query, method="POST", data=glb,
               content_type="model/gltf-binary")
    check(r.status == 200, "render: %r" % r)
    by_query = d.job(r.header("x-pbgi-job"))["settings"]
    typed = {"bounces": 0, "spp": 2, "preset": "draft", "max_solid_angle": 0.25,
             "cluster_sh": False, "method": "pbgi"}
    by_json = d.wait_job(d.submit(sha256(glb), width=8, height=8, settings=typed)["id"])
    check(by_json["state"] == "completed", "job: %s" % by_json)
    check(by_query == by_json["settings"], "views differ by route:\n  %s\n  %s"
          % (by_query, by_json["settings"]))
    for k, v in typed.items():
        check(by_query[k] == v and type(by_query[k]) is type(v), "%s: %r" % (k, by_query[k]))
    # Every setting is shown (the preset's values included), typed.
    check(by_query["surfel_count"] == 10000 and by_query["gather_spacing"] == 8,
          "the draft preset's values: %s" % by_query)
    check(isinstance(by_query["sh_tolerance"], float), "sh_tolerance: %r" % by_query)
    rows = json.loads(subprocess.run([harness_client(), "settings", "--json"], capture_output=True,
                                     text=True, check=True).stdout)
    check(sorted(by_query) == sorted(r["key"] for r in rows), "keys: %s" % sorted(by_query))


@test
def test_errors(make, source):
    d = make(["--workers", "1", "--max-queue", "2", "--max-upload-bytes", "64K",
              "--max-samples", "100000"]).start()
    sid = upload_box(d)
    # 400
    check_error(d.curl("/v1/jobs", method="POST", data="{not json", content_type="application/json"),
                400, "invalid_json")
    check_error(d.post_json("/v1/jobs", {"scene": sid, "bogus": 1}), 400, "invalid_request")
    e = check_error(d.post_json("/v1/jobs", {"scene": sid, "settings": {"bounce": 2}}), 400,
                    "invalid_settings")
    check(e.get("where") == "bounce", "where names the key: %s" % e)
    check_error(d.post_json("/v1/jobs", {"scene": sid, "settings": {"bounces": 1000}}), 400,
                "invalid_settings")
    check_error(d.post_json("/v1/jobs", {"scene": sid, "camera": 7}), 400, "invalid_request")
    check_error(d.post_json("/v1/jobs", {"scene": "xyz"}), 400, "invalid_id")
    check_error(d.get("/v1/jobs/not-a-job-id"), 400, "invalid_id")
    check_error(d.upload(b"glTF\x01\x00\x00\x00\x0c\x00\x00\x00"), 400, "invalid_glb")
    check_error(d.upload(b"NOPE" + b"\0" * 16), 400, "invalid_glb")
    # 404
    check_error(d.get("/v1/jobs/" + "0" * 32), 404, "not_found")
    check_error(d.get("/v1/nothing-here"), 404, "not_found")
    check_error(d.post_json("/v1/jobs", {"scene": "0" * 64}), 404, "not_found")
    # 409 (and 429 below): a running blocker and a queued job
    blocker = d.submit(sid, width=128, height=128, settings=SMALL)
    d.wait_phase(blocker["id"], "gathering")
    queued = d.submit(sid, width=16, height=16, settings=SMALL)
    check_error(d.get("/v1/jobs/%s/output.exr" % queued["id"]), 409, "not_completed")
    check_error(d.curl("/v1/scenes/" + sid, method="DELETE"), 409, "conflict")
    # 411: chunked, and a body route without Content-Length
    r = d.curl("/v1/jobs", method="POST", data='{"scene": "%s"}' % sid,
               content_type="application/json", headers=["Transfer-Encoding: chunked"])
    check_error(r, 411, "length_required")
    raw = parse_raw(raw_request(d.port, b"POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n"
                                b"Content-Type: application/json\r\n\r\n" % d.port, read_all=False))
    check(raw.status == 411 and json.loads(raw.body)["error"]["code"] == "length_required", repr(raw))
    # 413: over the upload cap, answered before the body is read
    big = d.curl("/v1/scenes", method="POST", data=b"glTF" + b"\0" * 70000,
                 content_type="model/gltf-binary")
    check_error(big, 413, "payload_too_large")
    t0 = time.time()
    raw = parse_raw(raw_request(d.port, b"POST /v1/scenes HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n"
                                b"Content-Type: model/gltf-binary\r\nContent-Length: 2147483648\r\n"
                                b"\r\n" % d.port + b"x" * 1024, read_all=False))
    check(raw.status == 413 and time.time() - t0 < 2, "2 GB Content-Length: %r" % raw)
    check(raw.header("connection") == "close", "413 must close the connection")
    # 415: wrong type, compressed body
    check_error(d.upload(scenes.box_glb(), "application/octet-stream"), 415,
                "unsupported_media_type")
    check_error(d.upload(scenes.box_glb(), "model/gltf+json"), 415, "unsupported_media_type")
    check_error(d.curl("/v1/jobs", method="POST", data="{}", content_type="text/plain"), 415)
    check_error(d.curl("/v1/scenes", method="POST", data=b"x" * 10,
                       content_type="model/gltf-binary", headers=["Content-Encoding: gzip"]),
                415, "unsupported_media_type")
    # 422: a well-formed GLB whose accessor runs past its buffer; a job over the sample limit
    e = check_error(d.upload(scenes.broken_accessor_glb()), 422, "invalid_scene")
    check("accessors" in e.get("where", "") + e["message"], "422 names the accessor: %s" % e)
    check_error(d.post_json("/v1/jobs", {"scene": sid, "width": 1000, "height": 1000}), 422,
                "limit_exceeded")
    # 429: the queue holds 2
    d.submit(sid, width=16, height=16, settings=SMALL)
    r = d.post_json("/v1/jobs", {"scene": sid, "width": 16, "height": 16, "settings": SMALL})
    check_error(r, 429, "queue_full")
    check(int(r.header("retry-after", "0")) > 0, "429 without Retry-After")
    # An idempotent replay is still answered while the queue is full.
    d.curl("/v1/jobs/%s/cancel" % queued["id"], method="POST")
    first = d.post_json("/v1/jobs", {"scene": sid, "width": 16, "height": 16, "settings": SMALL},
                        headers=["Idempotency-Key: job-abc-1"])
    check(first.status == 202, "idempotent first: %r" % first)
    replay = d.post_json("/v1/jobs", {"scene": sid, "width": 16, "height": 16, "settings": SMALL},
                         headers=["Idempotency-Key: job-abc-1"])
    check(replay.status == 200 and replay.json()["id"] == first.json()["id"], "replay: %r" % replay)
    check(replay.header("location") == first.header("location"), "replay Location")
    d.curl("/v1/jobs/%s/cancel" % blocker["id"], method="POST")

    # 401: a daemon with a token
    token_file = os.path.join(d.dir, "token")
    with open(token_file, "w") as f:
        f.write("s3cret-token-0123456789\n")
    t = make(["--token-file", token_file], "token").start()
    check_error(t.get("/v1/scenes"), 401, "unauthorized")
    r = t.get("/v1/scenes", headers=["Authorization: Bearer wrong-token-0123456789"])
    check_error(r, 401, "unauthorized")
    check(r.header("www-authenticate", "").startswith("Bearer"), "WWW-Authenticate")
    check(t.get("/v1/scenes", headers=["Authorization: Bearer s3cret-token-0123456789"]).status
          == 200, "right token")
    check(t.get("/livez").status == 200, "/livez needs no token")
    # A non-loopback listen address without a token is refused at startup.
    r = subprocess.run([d.exe, "--listen", "0.0.0.0:0", "--data-dir", os.path.join(d.dir, "x")],
                       capture_output=True)
    check(r.returncode != 0 and b"token" in r.stderr, "non-loopback without a token started")
    # 503: the data folder below its free-space floor
    full = make(["--min-free-disk", "1000000T"], "full").start()
    r = full.upload(scenes.box_glb())
    check_error(r, 503, "insufficient_storage")
    check(int(r.header("retry-after", "0")) > 0, "503 without Retry-After")
    check(d.get("/livez").status == 200, "daemon died")


@test
def test_limits(make, source):
    """The cheap pre-routing limits of the hardening issue."""
    d = make().start()
    sid = upload_box(d)
    check_error(d.get("/v1/scenes/" + "a" * 300), 414, "uri_too_long")
    check_error(d.get("/v1/jobs", headers=["Host: evil.example"]), 400, "invalid_host")
    check(d.get("/livez", headers=["Host: localhost:%d" % d.port]).status == 200, "localhost Host")
    deep = "[" * 100000 + "]" * 100000
    t0 = time.time()
    check_error(d.curl("/v1/jobs", method="POST", data=deep, content_type="application/json"),
                413)  # over the 64 KiB JSON cap
    shallow_but_deep = '{"scene": "%s", "settings": %s}' % (sid, "[" * 1000 + "]" * 1000)
    check_error(d.curl("/v1/jobs", method="POST", data=shallow_but_deep,
                       content_type="application/json"), 400, "invalid_json")
    deep_gltf = b'{"asset": {"version": "2.0"}, "extras": ' + b"[" * 100000 + b"]" * 100000 + b"}"
    check_error(d.upload(deep_gltf, "model/gltf+json"), 400, "invalid_json")
    check(time.time() - t0 < 5, "deep JSON took too long")
    bad_utf8 = b'{"scene": "' + sid.encode() + b'", "settings": {"preset": "\xff\xfe"}}'
    check_error(d.curl("/v1/jobs", method="POST", data=bad_utf8, content_type="application/json"),
                400, "invalid_json")
    for bad in ("../../etc/passwd", "%2e%2e%2f%2e%2e%2fetc%2fpasswd", "abc%00", "A" * 64,
                "0" * 63 + "%0a"):
        r = d.get("/v1/scenes/" + bad, extra=["--path-as-is"])
        check(r.status in (400, 404), "id %r: %r" % (bad, r))
        check_error(r, r.status)
    # Expect: 100-continue is answered from the headers alone: 413 over the cap, else 100.
    head = (b"POST /v1/scenes HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nContent-Type: model/gltf-binary\r\n"
            b"Expect: 100-continue\r\nContent-Length: %d\r\n\r\n")
    raw = parse_raw(raw_request(d.port, head % (d.port, 1 << 40), read_all=False))
    check(raw.status == 413, "Expect with 1 TB: %r" % raw)
    import socket
    glb = scenes.box_gltf(emission=3.0).replace(b" ", b"")
    s = socket.create_connection(("127.0.0.1", d.port), timeout=5)
    s.sendall((head % (d.port, len(glb))).replace(b"gltf-binary", b"gltf+json"))
    interim = s.recv(4096)
    check(interim.startswith(b"HTTP/1.1 100"), "no 100 Continue: %r" % interim)
    s.sendall(glb)
    final = parse_raw(raw_request_on(s))
    check(final.status == 201, "upload after 100 Continue: %r" % final)
    many = ["X-Filler-%d: x" % i for i in range(100)]
    check_error(d.get("/livez", headers=many), 431)
    raw = parse_raw(raw_request(d.port, b"GET /v1/jobs/%0d%0aX-Evil:%20yes HTTP/1.1\r\n" +
                                b"Host: 127.0.0.1:%d\r\n\r\n" % d.port, read_all=False))
    check(raw.status == 400 and "x-evil" not in raw.headers, "CRLF in path: %r" % raw)
    check(d.get("/livez").status == 200, "daemon died")


@test
def test_restart(make, source):
    d = make(["--workers", "1"]).start()
    sid = upload_box(d)
    done = d.wait_job(d.submit(sid, width=16, height=16, settings=SMALL)["id"])
    png = d.get("/v1/jobs/%s/output.png" % done["id"]).body
    running = slow_job(d, sid, size=80)
    queued = d.submit(sid, width=32, height=32, settings=SMALL)
    d.wait_phase(running["id"], "gathering")
    d.kill9()
    d.start()
    a, b = d.wait_job(running["id"]), d.wait_job(queued["id"])
    check(a["state"] == "completed" and a["attempt"] == 2, "running job after kill -9: %s" % a)
    check(b["state"] == "completed" and b["attempt"] == 1, "queued job after kill -9: %s" % b)
    check(d.get("/v1/jobs/%s/output.png" % a["id"]).body.startswith(PNG_MAGIC), "output")
    check(d.get("/v1/jobs/%s/output.png" % done["id"]).body == png, "earlier output lost")
    # A clean stop (SIGTERM) leaves a running job queued without spending an attempt.
    c = slow_job(d, sid, size=80)
    d.wait_phase(c["id"], "gathering")
    d.stop()
    d.start()
    c = d.wait_job(c["id"])
    check(c["state"] == "completed" and c["attempt"] == 1, "after SIGTERM: %s" % c)


@test
def test_crash_loop(make, source):
    d = make(["--workers", "1"]).start()
    sid = upload_box(d)
    job = slow_job(d, sid, size=128)
    for attempt in (1, 2, 3):
        j = d.wait_phase(job["id"], "gathering")
        check(j["attempt"] == attempt, "attempt %d: %s" % (attempt, j["attempt"]))
        d.kill9()
        d.start()
    j = d.wait_job(job["id"])
    check(j["state"] == "failed" and j["error"]["code"] == "crash_loop", "crash loop: %s" % j)
    log("after 3 crashes:", j["error"])


PROM_SAMPLE = re.compile(r'^([a-zA-Z_:][a-zA-Z0-9_:]*)(\{([a-zA-Z_][a-zA-Z0-9_]*="(\\.|[^"\\])*"'
                         r'(,[a-zA-Z_][a-zA-Z0-9_]*="(\\.|[^"\\])*")*)?\})? '
                         r'([-+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?|[-+]?Inf|NaN)( -?\d+)?$')


def parse_prometheus(text):
    """Validates text format 0.0.4 and returns {name: [(labels, value)]} and {family: type}."""
    types, samples = {}, {}
    for n, line in enumerate(text.split("\n")):
        if not line:
            continue
        if line.startswith("# TYPE "):
            parts = line.split()
            check(len(parts) == 4 and parts[3] in ("counter", "gauge", "histogram", "summary",
                                                   "untyped"), "line %d: %s" % (n, line))
            check(parts[2] not in types, "TYPE twice for " + parts[2])
            check(parts[2] not in samples, "TYPE after samples for " + parts[2])
            types[parts[2]] = parts[3]
            continue
        if line.startswith("#"):
            check(line.startswith("# HELP ") or line.startswith("# "), "line %d" % n)
            continue
        m = PROM_SAMPLE.match(line)
        check(m, "line %d is not a Prometheus sample: %r" % (n, line))
        labels = dict(re.findall(r'([a-zA-Z_][a-zA-Z0-9_]*)="((?:\\.|[^"\\])*)"', m.group(3) or ""))
        samples.setdefault(m.group(1), []).append((labels, float(m.group(7))))
    return samples, types


@test
def test_metrics(make, source):
    d = make().start()
    sid = upload_box(d)
    d.wait_job(d.submit(sid, width=16, height=16, settings=SMALL)["id"])
    d.wait_job(d.submit(sid, width=16, height=16, camera=1, settings=SMALL)["id"])
    r = d.get("/metrics")
    check(r.status == 200 and r.header("content-type", "").startswith("text/plain"), repr(r))
    samples, types = parse_prometheus(r.body.decode())
    states = {lab["state"]: v for lab, v in samples["pbgid_jobs"]}
    check(states.get("completed") == 2 and "queued" in states and "failed" in states, str(states))
    check(samples["pbgid_queue_length"][0][1] == 0, "queue length")
    check(samples["pbgid_cache_hits_total"][0][1] == 1, "hits")
    check(samples["pbgid_cache_misses_total"][0][1] == 1, "misses")
    check(samples["pbgid_cache_bytes"][0][1] > 0, "cache bytes")
    check(types["pbgid_render_seconds"] == "histogram", "histogram type")
    buckets = samples["pbgid_render_seconds_bucket"]
    values = [v for _, v in buckets]
    check(values == sorted(values), "buckets not cumulative")
    check(buckets[-1][0]["le"] == "+Inf" and buckets[-1][1] == 2, "+Inf bucket")
    check(samples["pbgid_render_seconds_count"][0][1] == 2, "_count")
    for name in samples:
        family = re.sub(r"_(bucket|sum|count)$", "", name)
        check(name in types or family in types, "no TYPE for " + name)


@test
def test_openapi(make, source):
    """The spec parses, every route in it exists on the daemon, and every route has examples."""
    path = os.path.join(source, "api", "openapi.yaml")
    try:
        import yaml  # python3-yaml
        with open(path) as f:
            spec = yaml.safe_load(f)
    except ImportError:
        # CMake may have found a Python without PyYAML; Debian's python3-yaml is for /usr/bin.
        r = subprocess.run(["/usr/bin/python3", "-c", "import json, sys, yaml; "
                            "print(json.dumps(yaml.safe_load(open(sys.argv[1])), default=str))",
                            path], capture_output=True, text=True)
        check(r.returncode == 0, "cannot parse the spec (install python3-yaml): " + r.stderr)
        spec = json.loads(r.stdout)
    check(str(spec.get("openapi", "")).startswith("3."), "not an OpenAPI 3 document")
    check(spec["paths"], "no paths")
    d = make().start()
    samples = {"id": "0" * 64, "job_id": "0" * 32, "scene_id": "0" * 64}
    count = 0
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            if method not in ("get", "post", "put", "patch", "delete", "head"):
                continue
            check("responses" in op and op.get("summary"), "%s %s lacks summary/responses"
                  % (method, path))
            text = json.dumps(op)
            check('"example' in text or "examples" in text, "%s %s has no example" % (method, path))
            url = path
            for p in re.findall(r"\{([a-z_]+)\}", path):
                url = url.replace("{%s}" % p, samples.get(p, "0" * 32))
            data = "{}" if method in ("post", "patch") else None
            ctype = "application/json"
            if path in ("/v1/scenes", "/v1/render"):
                ctype = "model/gltf-binary"
            extra = ["--max-time", "2"] if url.endswith("/events") else []
            r = d.curl(url, method=method.upper(), data=data,
                       content_type=ctype if data else None, extra=extra, timeout=5)
            routeless = r.status == 404 and b"no such route" in r.body
            check(not routeless and r.status != 405, "%s %s is not served: %r" % (method, path, r))
            count += 1
    log("%d operations in the spec, all served" % count)


@test
def test_systemd(make, source):
    unit = os.path.join(source, "deploy", "pbgid.service")
    exe = shutil.which("systemd-analyze")
    if not exe:
        raise Skip("systemd-analyze is not installed")
    # verify checks that ExecStart exists: point it at the binary under test.
    d = make()
    tmp = os.path.join(d.dir, "verify")
    os.makedirs(tmp, exist_ok=True)
    with open(unit) as f:
        text = f.read()
    exe_path = os.path.abspath(d.exe)
    text = re.sub(r"ExecStart=(\S+)", "ExecStart=" + exe_path, text)
    local = os.path.join(tmp, "pbgid.service")
    with open(local, "w") as f:
        f.write(text)
    r = subprocess.run([exe, "verify", local], capture_output=True, text=True)
    out = (r.stdout + r.stderr).strip()
    log("systemd-analyze verify:", out or "(clean)")
    check(r.returncode == 0, "systemd-analyze verify failed: " + out)
    for key in ("DynamicUser=yes", "StateDirectory=pbgid", "ProtectSystem=strict",
                "NoNewPrivileges=yes"):
        check(key in text, "unit lacks " + key)


@test
def test_client(make, source):
    """pbgi submit / jobs / cancel against a real daemon (skipped when no client is given)."""
    exe = harness_client()
    check(os.path.exists(exe), "the pbgi client %s does not exist" % exe)
    helptext = subprocess.run([exe, "--help"], capture_output=True, text=True).stdout
    for command in ("submit", "jobs", "cancel"):
        check(command in helptext, "pbgi has no %s subcommand: %s" % (command, helptext))
    d = make().start()
    server = ["--server", "http://127.0.0.1:%d" % d.port]
    scene = os.path.join(d.dir, "box.glb")
    with open(scene, "wb") as f:
        f.write(scenes.box_glb())
    out = os.path.join(d.dir, "box.png")
    for camera in ("0", "1"):
        r = subprocess.run([exe, "submit", scene, "-o", out, "--camera", camera, "--width", "24",
                            "--height", "24", "--set", "surfel_count=3000"] + server,
                           capture_output=True, text=True, timeout=scaled(120))
        check(r.returncode == 0, "pbgi submit: %s" % r.stderr)
        with open(out, "rb") as f:
            check(f.read(8) == PNG_MAGIC, "pbgi submit wrote no PNG")
    check("cache hit" in r.stderr, "second submit was not a cache hit: %s" % r.stderr)
    uploads = d.log().count("POST /v1/scenes")
    check(uploads == 1, "scene uploaded %d times (the second submit must skip it)" % uploads)
    r = subprocess.run([exe, "jobs"] + server, capture_output=True, text=True)
    check(r.returncode == 0 and r.stdout.count("completed") == 2, "pbgi jobs: %s" % r.stdout)
    r = subprocess.run([exe, "cancel", "0" * 32] + server, capture_output=True, text=True)
    check(r.returncode != 0 and "not found" in r.stderr, "pbgi cancel unknown: %s" % r.stderr)


def png_pixels(data):
    """Decodes an 8-bit, non-interlaced RGB or RGBA PNG (what pbgid writes) to a flat list."""
    import zlib
    check(data[:8] == PNG_MAGIC, "not a PNG")
    at, idat, width, height, channels = 8, b"", 0, 0, 0
    while at < len(data):
        n, kind = struct.unpack_from(">I4s", data, at)
        body = data[at + 8:at + 8 + n]
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack_from(">IIBB", body)
            check(depth == 8 and colour in (2, 6), "PNG depth %d colour %d" % (depth, colour))
            channels = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += body
        at += 12 + n
    raw, stride, out, prev = zlib.decompress(idat), width * channels, [], [0] * width * channels
    for y in range(height):
        f, line = raw[y * (stride + 1)], list(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - channels] if i >= channels else 0
            b, c = prev[i], prev[i - channels] if i >= channels else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                pred = a if pa <= pb and pa <= pc else b if pb <= pc else c
                line[i] = (line[i] + pred) & 255
        out.extend(line)
        prev = line
    return out


def cornell(source, strength=None):
    with open(os.path.join(source, "examples", "cornell.gltf"), "rb") as f:
        doc = json.loads(f.read())
    if strength is not None:
        for m in doc["materials"]:
            if "KHR_materials_emissive_strength" in m.get("extensions", {}):
                m["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"] = strength
    return json.dumps(doc).encode()


@test
def test_relight(make, source):
    """A scene uploaded again with other emission reuses the cached surfel geometry and octree
    shape, re-lights only, and renders exactly what a from-scratch bake of it renders."""
    d = make(["--workers", "1"]).start()
    settings = {"surfel_count": 3000, "bounces": 2}
    job = dict(width=32, height=32, camera=0, settings=settings)

    def render(body):
        r = d.upload(body, "model/gltf+json")
        check(r.status in (200, 201), "upload: %r" % r)
        j = d.wait_job(d.submit(r.json()["id"], **job)["id"])
        check(j["state"] == "completed", str(j))
        return j, png_pixels(d.get("/v1/jobs/%s/output.png" % j["id"]).body)

    first, px1 = render(cornell(source))
    check(first["cache"]["point_cloud"] == "miss" and first["cache"]["geometry"] == "miss",
          "first: %s" % first["cache"])
    relit, px2 = render(cornell(source, strength=6.0))  # another body, same geometry
    log("full bake timings_ms:", first["timings_ms"])
    log("relight timings_ms:  ", relit["timings_ms"])
    check(relit["scene"] != first["scene"], "the second body must hash differently")
    check(relit["cache"]["point_cloud"] == "miss", "other emission hit the lit cloud: %s"
          % relit["cache"])
    check(relit["cache"]["geometry"] == "hit", "geometry not reused: %s" % relit["cache"])
    check(relit["cache"]["geometry_key"] == first["cache"]["geometry_key"], "geometry keys")
    check(relit["cache"]["key"] != first["cache"]["key"], "lit keys must differ")
    t1, t2 = first["timings_ms"], relit["timings_ms"]
    check(t2["bake_geometry"] == 0 and t1["bake_geometry"] > 0, "geometry stage ran again")
    check(t2["bake_saved"] == t1["bake_geometry"], "saved time is the first geometry bake")
    # The relight spent its bake time on lighting alone (wall-clock totals are only logged: the
    # geometry stage is a small share of Step I, below the noise of a shared machine).
    check(abs(t2["bake"] - t2["bake_lighting"]) < 1 and
          abs(t1["bake"] - t1["bake_geometry"] - t1["bake_lighting"]) < 1,
          "bake is not the sum of its stages: %s %s" % (t1, t2))
    log("bake: full %.1f ms, relight %.1f ms (geometry stage %.1f ms saved)"
        % (t1["bake"], t2["bake"], t2["bake_saved"]))
    # Dimmer light: every channel's mean drops (17 -> 6 is a factor of ~2.8 in the direct part).
    mean1, mean2 = sum(px1) / len(px1), sum(px2) / len(px2)
    log("mean 8-bit value: first %.2f, relit %.2f" % (mean1, mean2))
    check(mean2 < 0.8 * mean1, "the relit image is not darker: %.2f vs %.2f" % (mean2, mean1))
    c = d.get("/v1/cache").json()
    log("cache:", c)
    g = c["geometry"]
    check(g["entries"] == 1 and g["hits"] == 1 and g["misses"] == 1 and g["bytes"] > 0, str(g))
    check(c["entries"] == 2 and c["misses"] == 2, "two lit clouds: %s" % c)
    check(c["total_bytes"] == c["bytes"] + g["bytes"], "total bytes")

    # From scratch: both levels emptied, the second scene baked whole gives the same pixels.
    c = d.curl("/v1/cache", method="DELETE").json()
    check(c["entries"] == 0 and c["geometry"]["entries"] == 0, "DELETE /v1/cache: %s" % c)
    scratch, px3 = render(cornell(source, strength=6.0))
    check(scratch["cache"]["geometry"] == "miss" and scratch["cache"]["point_cloud"] == "miss",
          "scratch: %s" % scratch["cache"])
    check(scratch["cache"]["key"] == relit["cache"]["key"], "same lit key from scratch")
    diff = sum(1 for a, b in zip(px2, px3) if a != b)
    check(diff == 0, "relit and from-scratch images differ in %d of %d values" % (diff, len(px2)))
    # After a restart the lit cloud comes from disk (the geometry level is memory-only and is
    # not needed then), with the same pixels.
    d.stop()
    d.start()
    again, px4 = render(cornell(source, strength=6.0))
    check(again["cache"]["point_cloud"] == "hit" and again["cache"]["source"] == "disk" and
          again["cache"]["geometry"] == "not_needed", "after restart: %s" % again["cache"])
    check(px4 == px3, "disk cloud renders differently")


@test
def test_bake_progress(make, source):
    """The job's progress rises during baking (placement, direct, bounces), in GET and SSE."""
    d = make(["--workers", "1"]).start()
    r = d.upload(cornell(source), "model/gltf+json")
    sid = r.json()["id"]
    # bounce_spacing 1: every surfel gathers, so the bake lasts long enough to be polled (the
    # sparse default bakes this scene in ~0.1 s, faster than the polls).
    j = d.submit(sid, width=16, height=16,
                 settings={"surfel_count": 5000, "bounces": 3, "bounce_spacing": 1})
    events = []

    def listen():
        r = d.curl("/v1/jobs/%s/events" % j["id"], timeout=120)
        events.append(r.body.decode())

    t = threading.Thread(target=listen)
    t.start()
    seen = []
    while True:
        v = d.job(j["id"])
        if v["state"] not in ("queued", "running"):
            break
        if v["phase"] == "baking":
            seen.append(v["progress"])
        time.sleep(0.02)
    t.join()
    check(v["state"] == "completed", str(v))
    log("progress while baking (%d polls): %s" % (len(seen), sorted(set(seen))[:12]))
    check(len(set(seen)) >= 3, "progress did not move during baking: %s" % sorted(set(seen)))
    check(seen == sorted(seen), "progress went back during baking")
    check(min(seen) >= 0.03 and max(seen) <= 0.5, "baking outside its share: %s" % seen)
    sse = [json.loads(line[6:]) for line in events[0].splitlines() if line.startswith("data: ")]
    baking = [e["progress"] for e in sse if e.get("phase") == "baking"]
    log("SSE progress while baking:", baking)
    check(len(set(baking)) >= 2, "SSE showed no bake progress: %s" % baking)
    overall = [e["progress"] for e in sse if e.get("state") == "running"]
    check(overall == sorted(overall), "SSE progress went back: %s" % overall)


@test
def test_bounded(make, source):
    """--scene-store-bytes evicts unused least-recently-used scenes and answers 507 when only
    scenes that jobs need are left; --job-retention deletes old finished jobs and outputs."""
    bodies = [scenes.box_glb(emission=e) for e in (8.0, 9.0, 10.0)]
    size = max(len(b) for b in bodies)
    budget = 2 * size + size // 2  # room for two scenes
    d = make(["--workers", "1", "--scene-store-bytes", str(budget), "--job-retention", "2",
              "--prepared-bytes", "1"]).start()
    help_text = subprocess.run([d.exe, "--help"], capture_output=True, text=True).stdout
    for flag in ("--scene-store-bytes", "--prepared-bytes", "--job-retention"):
        check(flag in help_text, "%s missing from --help" % flag)
    bad = subprocess.run([d.exe, "--job-retention", "7 days"], capture_output=True, text=True)
    check(bad.returncode == 2 and "--job-retention" in bad.stderr, "bad retention: %s" % bad.stderr)

    ids = []
    for b in bodies[:2]:
        r = d.upload(b)
        check(r.status == 201, "upload: %r" % r)
        ids.append(r.json()["id"])
    # Both scenes are needed by jobs (one running, one queued): the third upload does not fit.
    running = slow_job(d, ids[0], size=160)
    queued = slow_job(d, ids[1], size=16)
    d.wait_phase(running["id"], "gathering")
    r = d.upload(bodies[2])
    err = check_error(r, 507, "insufficient_storage")
    check(str(budget) in err["message"], "507 names no limit: %s" % err)
    check(d.get("/v1/scenes/" + ids[0]).status == 200 and d.get("/v1/scenes/" + ids[1]).status
          == 200, "a scene a job needs was evicted")
    d.curl("/v1/jobs/%s/cancel" % running["id"], method="POST")
    d.wait_job(running["id"])
    d.wait_job(queued["id"])
    # Now the least recently used scene goes (the first: its job ran before the second's).
    r = d.upload(bodies[2])
    check(r.status == 201, "upload after the jobs ended: %r" % r)
    check(d.get("/v1/scenes/" + ids[0]).status == 404, "LRU scene not evicted")
    check(d.get("/v1/scenes/" + ids[1]).status == 200, "the wrong scene was evicted")
    third = r.json()["id"]

    # Retention 2: of four finished jobs the two oldest are deleted with their outputs.
    jobs = [running, queued]
    for cam in (0, 1):
        jobs.append(d.wait_job(d.submit(third, width=16, height=16, camera=cam,
                                        settings=SMALL)["id"]))
    outputs = os.path.join(d.data, "outputs")
    for j in jobs[:2]:
        check(d.get("/v1/jobs/" + j["id"]).status == 404, "job %s not pruned" % j["id"])
        check(not glob.glob(os.path.join(outputs, j["id"] + ".*")), "output left")
    for j in jobs[2:]:
        check(d.get("/v1/jobs/" + j["id"]).status == 200, "kept job %s gone" % j["id"])
        check(d.get("/v1/jobs/%s/output.png" % j["id"]).status == 200, "kept output gone")
    # --prepared-bytes 1: only the newest prepared scene stays loaded (three were prepared).
    samples, _ = parse_prometheus(d.get("/metrics").body.decode())
    log("prepared:", samples["pbgid_prepared_scenes"], samples["pbgid_prepared_bytes"],
        "stored:", samples["pbgid_scene_store_bytes"], "evictions:",
        samples["pbgid_scene_evictions_total"])
    check(samples["pbgid_prepared_scenes"][0][1] == 1, "prepared LRU ignores --prepared-bytes")
    check(samples["pbgid_prepared_bytes"][0][1] > 0, "prepared bytes")
    check(samples["pbgid_scene_store_bytes"][0][1] <= budget, "store over budget")
    check(samples["pbgid_scene_evictions_total"][0][1] == 1, "one scene evicted")


if __name__ == "__main__":
    main(TESTS)
