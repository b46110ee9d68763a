#!/usr/bin/env python3
"""Issue 18's tests: what a hostile client or a fault did to pbgid that did not hold. Each test
starts the real daemon on 127.0.0.1 (a free port, a temporary data folder), attacks or injects
one fault, and checks the answer the API promises. Each is one CTest test
(`server.attack_NAME`); run one by hand with
  python3 tests/server/test_attack.py --pbgid build/server/pbgid --source . NAME
A test that needs root (a tmpfs data folder) exits 77 elsewhere, with the reason."""
import json
import os
import socket
import stat
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scenes  # noqa: E402
from harness import (Skip, TestFailure, check, log, main, mount_tmpfs_data, parse_raw,  # noqa: E402
                     raw_request, scaled, umount_data)

TINY = {"surfel_count": 500, "bounces": 0, "direct_samples": 1}
SMALL = {"surfel_count": 3000}
TESTS = {}


def test(fn):
    TESTS[fn.__name__[5:]] = fn
    return fn


def upload_box(d, data=None):
    r = d.upload(data or scenes.box_glb())
    check(r.status in (200, 201), "upload: %r" % r)
    return r.json()["id"]


def check_error(r, status, code=None, where=None):
    check(r.status == status, "expected %d, got %r" % (status, r))
    e = r.json()["error"]
    if code:
        check(e["code"] == code, "expected code %s, got %s" % (code, e))
    if where is not None:
        check(e.get("where") == where, "expected where %r, got %s" % (where, e))
    return e


def raw(d, head, body=b""):
    """One raw request (head without the Host line) and its parsed answer."""
    data = head.replace(b"\r\n", b"\r\nHost: 127.0.0.1:%d\r\n" % d.port, 1) + body
    return parse_raw(raw_request(d.port, data, read_all=False))


# --------------------------------------------------------------------------------------------
@test
def test_host_check(make, source):
    """DNS rebinding: a loopback daemon without a token answers only Host values that are
    loopback IP literals (127.0.0.0/8 as a dotted quad, [::1]), localhost, or --allow-host names,
    each with our port or none. Names that merely start with 127. resolve anywhere."""
    d = make(["--allow-host", "render.example"]).start()
    p = d.port
    ok = ["127.0.0.1:%d" % p, "127.0.0.1", "127.9.8.7:%d" % p, "[::1]:%d" % p, "[::1]",
          "localhost:%d" % p, "LocalHost", "render.example", "render.example:%d" % p,
          "RENDER.example"]
    bad = ["127.evil.com", "127.0.0.1.nip.io", "127.0.0.1.nip.io:%d" % p, "127.evil.com:%d" % p,
           "127.1", "127.0.0.1:%d" % (p + 1), "127.0.0.1:", "127.0.0.1:x", "[::1", "[::2]:%d" % p,
           "::1", "128.0.0.1", "localhost.evil.com", "render.example.evil.com",
           "render.example:%d" % (p + 1), "0x7f000001", "127.0.0.01"]
    for h in ok:
        r = d.get("/v1/scenes", headers=["Host: " + h])
        check(r.status == 200, "Host %r refused: %r" % (h, r))
    for h in bad:
        r = d.get("/v1/scenes", headers=["Host: " + h])
        check_error(r, 400, "invalid_host", "Host")
    # The listen address itself: a name that starts with 127. is not loopback, so it needs a
    # token like any other non-loopback address.
    r = subprocess.run([d.exe, "--listen", "127.evil.com:0", "--data-dir",
                        os.path.join(d.dir, "x")], capture_output=True, timeout=scaled(20))
    check(r.returncode == 2 and b"token" in r.stderr,
          "--listen 127.evil.com without a token: %d %r" % (r.returncode, r.stderr[-300:]))


@test
def test_auth(make, source):
    """The bearer scheme is case-insensitive (RFC 9110 11.1); a token file others can read gets a
    warning; the data folder is created 0700 and the database 0600."""
    token = "s3cret-token-0123456789"
    tf = os.path.join(tempfile.mkdtemp(prefix="pbgid-token-"), "token")
    with open(tf, "w") as f:
        f.write(token + "\n")
    os.chmod(tf, 0o644)
    d = make(["--token-file", tf], "open").start()
    for scheme in ("Bearer", "bearer", "BEARER", "bEaReR"):
        r = d.get("/v1/scenes", headers=["Authorization: %s %s" % (scheme, token)])
        check(r.status == 200, "scheme %s: %r" % (scheme, r))
    for a in ("Bearer " + token[:-1], "Bearer " + token + "x", "Bearer", "Basic " + token,
              "Bearer" + token, token, "Bearer  " + token[1:]):
        check_error(d.get("/v1/scenes", headers=["Authorization: " + a]), 401, "unauthorized")
    log_text = d.log()
    check("token" in log_text and "readable" in log_text,
          "no warning for a world-readable token file:\n" + log_text[-1500:])
    mode = stat.S_IMODE(os.stat(d.data).st_mode)
    check(mode == 0o700, "data folder mode %o, expected 700" % mode)
    for name in ("pbgid.sqlite", "pbgid.sqlite-wal", "pbgid.sqlite-shm"):
        path = os.path.join(d.data, name)
        if name == "pbgid.sqlite" or os.path.exists(path):
            mode = stat.S_IMODE(os.stat(path).st_mode)
            check(mode & 0o077 == 0, "%s mode %o: readable by others" % (name, mode))
    os.chmod(tf, 0o600)
    q = make(["--token-file", tf], "closed").start()
    check("readable" not in q.log(), "warned about a 0600 token file:\n" + q.log()[-1500:])


@test
def test_strict_json(make, source):
    """Duplicate JSON keys are refused (400 with `where`), not last-wins; so are two
    Content-Length headers (request smuggling)."""
    d = make().start()
    sid = upload_box(d)

    def post(text, path="/v1/jobs", method="POST"):
        return d.curl(path, method=method, data=text, content_type="application/json")

    check_error(post('{"scene": "%s", "scene": "%s"}' % (sid, sid)), 400, "invalid_json", "scene")
    check_error(post('{"scene": "%s", "settings": {"bounces": 0, "bounces": 9}}' % sid), 400,
                "invalid_json", "settings.bounces")
    check_error(post('{"scene": "%s", "camera": {"position": [0,0,5], "look_at": [0,0,0], '
                     '"look_at": [1,0,0]}}' % sid), 400, "invalid_json", "camera.look_at")
    # The same key in two sibling objects is fine.
    r = post('{"scene": "%s", "width": 8, "height": 8, "settings": {"bounces": 0}, '
             '"outputs": ["png"]}' % sid)
    check(r.status == 202, "a valid body: %r" % r)
    job = r.json()["id"]
    check_error(post('{"priority": 1, "priority": 2}', "/v1/jobs/" + job, "PATCH"), 400,
                "invalid_json", "priority")
    body = b'{"scene": "%s"}' % sid.encode()
    for lengths in ((len(body), len(body)), (len(body), 5), (5, len(body))):
        head = (b"POST /v1/jobs HTTP/1.1\r\nContent-Type: application/json\r\n" +
                b"".join(b"Content-Length: %d\r\n" % n for n in lengths) + b"\r\n")
        r = raw(d, head, body)
        check(r.status == 400 and json.loads(r.body)["error"]["where"] == "Content-Length",
              "two Content-Length %s: %r" % (lengths, r))
    check(d.get("/livez").status == 200, "daemon died")


@test
def test_output_checksum(make, source):
    """An output file changed on disk after its job recorded it is not served as it is: the
    job's outputs carry a SHA-256, checked on every download."""
    d = make().start()
    sid = upload_box(d)
    j = d.submit(sid, width=16, height=16, settings=TINY, outputs=["png", "exr"])
    j = d.wait_job(j["id"])
    check(j["state"] == "completed", "job: %s" % j)
    good = d.get("/v1/jobs/%s/output.png" % j["id"])
    check(good.status == 200 and good.body.startswith(b"\x89PNG"), "download: %r" % good)
    path = os.path.join(d.data, "outputs", j["id"] + ".png")
    data = bytearray(open(path, "rb").read())
    data[len(data) // 2] ^= 0x40  # same size, one bit off
    with open(path, "wb") as f:
        f.write(data)
    check_error(d.get("/v1/jobs/%s/output.png" % j["id"]), 500, "output_corrupt", "output")
    with open(path, "wb") as f:
        f.write(good.body[:-10])  # truncated
    check_error(d.get("/v1/jobs/%s/output.png" % j["id"]), 500, "output_corrupt", "output")
    exr = d.get("/v1/jobs/%s/output.exr" % j["id"])
    check(exr.status == 200 and exr.body[:4] == b"\x76\x2f\x31\x01", "the untouched EXR: %r" % exr)


@test
def test_scene_rehash(make, source):
    """A stored scene file whose bytes no longer hash to its id is not rendered: the job fails
    scene_corrupt, the file is set aside, and uploading the scene again repairs it."""
    d = make().start()
    glb = scenes.box_glb()
    sid = upload_box(d, glb)
    path = os.path.join(d.data, "scenes", sid + ".glb")
    stored = open(path, "rb").read()
    check(stored == glb, "stored bytes differ from the upload")
    # A change that still loads (a string in the JSON chunk): rendering it would go unnoticed.
    bad = stored.replace(b"tests/server/scenes.py", b"tests/server/scenes.pY")
    check(bad != stored, "scene has no marker string")
    with open(path, "wb") as f:
        f.write(bad)
    j = d.wait_job(d.submit(sid, width=8, height=8, settings=TINY)["id"])
    check(j["state"] == "failed" and j["error"]["code"] == "scene_corrupt",
          "job on a corrupt scene: %s" % j)
    check("upload" in j["error"]["message"], "the error says to upload again: %s" % j["error"])
    r = d.upload(glb)
    check(r.status in (200, 201) and r.json()["id"] == sid, "upload again: %r" % r)
    check(open(path, "rb").read() == glb, "the stored file was not repaired")
    j = d.wait_job(d.submit(sid, width=8, height=8, settings=TINY)["id"])
    check(j["state"] == "completed", "job after the repair: %s" % j)


@test
def test_bad_sizes(make, source):
    """Negative byte sizes are refused at startup with the flag's name, not wrapped to 2^64-1."""
    d = make()
    for flag in ("--min-free-disk", "--cache-bytes", "--cache-disk-bytes", "--max-upload-bytes",
                 "--scene-store-bytes", "--prepared-bytes", "--max-job-memory"):
        for value in ("-1", "-5M", " -1"):
            cmd = [d.exe, "--listen", "127.0.0.1:0", "--data-dir", os.path.join(d.dir, "x"),
                   flag + "=" + value]
            try:
                r = subprocess.run(cmd, capture_output=True, timeout=5)
            except subprocess.TimeoutExpired:
                raise TestFailure("%s=%s started the daemon" % (flag, value))
            check(r.returncode == 2 and flag.encode() in r.stderr,
                  "%s=%s: exit %d, %r" % (flag, value, r.returncode, r.stderr[-300:]))


@test
def test_idempotency_mismatch(make, source):
    """An Idempotency-Key reused with another body or scene is a client's mistake: 422, never
    the first job passed off as this one."""
    d = make(["--workers", "1"]).start()
    sid = upload_box(d)
    other = upload_box(d, scenes.box_glb(emission=3.0))
    body = {"scene": sid, "width": 8, "height": 8, "settings": TINY, "outputs": ["png"]}
    key = ["Idempotency-Key: k-1"]
    first = d.post_json("/v1/jobs", body, headers=key)
    check(first.status == 202, "first: %r" % first)
    again = d.post_json("/v1/jobs", dict(body), headers=key)
    check(again.status == 200 and again.json()["id"] == first.json()["id"], "replay: %r" % again)
    # The same request written differently (key order, defaults spelled out) is the same job.
    same = {"outputs": ["png"], "settings": dict(TINY), "height": 8, "width": 8, "scene": sid,
            "priority": 50}
    r = d.post_json("/v1/jobs", same, headers=key)
    check(r.status == 200 and r.json()["id"] == first.json()["id"], "equivalent body: %r" % r)
    for change in ({"width": 9}, {"scene": other}, {"settings": dict(TINY, seed=3)},
                   {"outputs": ["exr"]}, {"priority": 7}):
        r = d.post_json("/v1/jobs", dict(body, **change), headers=key)
        e = check_error(r, 422, "idempotency_mismatch", "Idempotency-Key")
        check(first.json()["id"] in e["message"], "the message names the first job: %s" % e)
    # The one-call route: the same key with another query string or another scene.
    q = "/v1/render?width=8&height=8&bounces=0&surfel_count=500&direct_samples=1"
    k2 = ["Idempotency-Key: k-2"]
    r = d.curl(q, method="POST", data=scenes.box_glb(), content_type="model/gltf-binary",
               headers=k2)
    check(r.status == 200, "one-call render: %r" % r)
    r = d.curl(q.replace("width=8", "width=9"), method="POST", data=scenes.box_glb(),
               content_type="model/gltf-binary", headers=k2)
    check_error(r, 422, "idempotency_mismatch", "Idempotency-Key")
    r = d.curl(q, method="POST", data=scenes.box_glb(emission=3.0),
               content_type="model/gltf-binary", headers=k2)
    check_error(r, 422, "idempotency_mismatch", "Idempotency-Key")


def race(fns):
    """Runs the callables at the same moment on threads; returns their results in order."""
    out = [None] * len(fns)
    gate = threading.Barrier(len(fns))

    def run(i):
        gate.wait()
        out[i] = fns[i]()

    ts = [threading.Thread(target=run, args=(i,)) for i in range(len(fns))]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    return out


class Prepared:
    """A request sent but for its last byte, so racing requests start within microseconds."""

    def __init__(self, port, data):
        self.s = socket.create_connection(("127.0.0.1", port), timeout=30)
        self.s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.s.sendall(data[:-1])
        self.last = data[-1:]

    def finish(self):
        self.s.sendall(self.last)
        buf = b""
        try:
            while b"\r\n\r\n" not in buf:
                c = self.s.recv(65536)
                if not c:
                    break
                buf += c
            head, _, body = buf.partition(b"\r\n\r\n")
            n = 0
            for line in head.split(b"\r\n"):
                if line.lower().startswith(b"content-length:"):
                    n = int(line.split(b":")[1])
            while len(body) < n:
                c = self.s.recv(65536)
                if not c:
                    break
                body += c
            return parse_raw(head + b"\r\n\r\n" + body)
        finally:
            self.s.close()


@test
def test_submit_delete_race(make, source):
    """Submit and scene delete at the same moment, many times: either the delete wins (204, and
    the submit gets 404) or the submit wins (202, and the delete gets 409, or 204 once the job,
    8x8 pixels, has already completed); a job that got its 202 always completes. Also an upload
    that evicts under --scene-store-bytes, racing a submit for the scene it would evict."""
    d = make(["--workers", "1"]).start()
    glb = scenes.box_glb()
    trials = int(os.environ.get("PBGI_RACE_TRIALS", "40"))
    outcomes = {}
    accepted = []
    for i in range(trials):
        sid = upload_box(d, glb)
        body = json.dumps({"scene": sid, "width": 8, "height": 8, "settings": TINY,
                           "outputs": ["png"]}).encode()
        sub = Prepared(d.port, b"POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n"
                       b"Content-Type: application/json\r\nContent-Length: %d\r\n\r\n"
                       % (d.port, len(body)) + body)
        dele = Prepared(d.port, b"DELETE /v1/scenes/%s HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n"
                        b"Content-Length: 0\r\n\r\n" % (sid.encode(), d.port))
        s, x = race([sub.finish, dele.finish])
        pair = (s.status, x.status)
        outcomes[pair] = outcomes.get(pair, 0) + 1
        check(pair in ((202, 409), (202, 204), (404, 204)),
              "trial %d: submit %r, delete %r" % (i, s, x))
        if s.status == 202:
            accepted.append(json.loads(s.body)["id"])
            j = d.wait_job(accepted[-1])
            check(j["state"] == "completed", "trial %d: accepted job lost: %s" % (i, j))
            # A 204 delete is right only if the job had already finished: it then completed
            # above, where a delete that won while the job waited would have failed it.
            if x.status == 409:
                check(d.curl("/v1/scenes/" + sid, method="DELETE").status == 204,
                      "cleanup delete")
    log("submit vs delete, %d trials: %s" % (trials, outcomes))
    check(len(accepted) == outcomes.get((202, 409), 0) + outcomes.get((202, 204), 0),
          "accepted count")

    # Eviction: a store that holds one scene; uploading a second evicts the first unless a job
    # needs it.
    e = make(["--workers", "1", "--scene-store-bytes", str(len(glb) + 100)], "evict").start()
    other = scenes.box_glb(emission=3.0)
    lost = 0
    for i in range(trials // 2):
        a, b = (glb, other) if i % 2 == 0 else (other, glb)
        sid = upload_box(e, a)
        body = json.dumps({"scene": sid, "width": 8, "height": 8, "settings": TINY,
                           "outputs": ["png"]}).encode()
        sub = Prepared(e.port, b"POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n"
                       b"Content-Type: application/json\r\nContent-Length: %d\r\n\r\n"
                       % (e.port, len(body)) + body)
        up = Prepared(e.port, b"POST /v1/scenes HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n"
                      b"Content-Type: model/gltf-binary\r\nContent-Length: %d\r\n\r\n"
                      % (e.port, len(b)) + b)
        s, u = race([sub.finish, up.finish])
        check(s.status in (202, 404) and u.status in (201, 507), "evict trial %d: %r %r" %
              (i, s, u))
        if s.status == 202:
            j = e.wait_job(json.loads(s.body)["id"])
            lost += j["state"] != "completed"
            check(j["state"] == "completed", "evict trial %d: accepted job lost: %s" % (i, j))
        # Leave only b stored for the next trial's upload of a.
        if u.status == 507:
            check(e.curl("/v1/scenes/" + sid, method="DELETE").status == 204, "cleanup")
            upload_box(e, b)
    check(d.get("/livez").status == 200 and e.get("/livez").status == 200, "daemon died")


@test
def test_disk_full_requeue(make, source):
    """Fault: SQLite itself meets a full disk (a 16 MiB tmpfs data folder filled to 0 bytes)
    while a worker records its jobs. The jobs whose state could not be recorded go back to the
    queue, and once space returns they complete, without a restart (root only)."""
    d = make(["--workers", "1", "--threads", "1", "--min-free-disk", "0", "--cache-bytes", "1K"])
    mount_tmpfs_data(d, "16m", "0700")
    filler = os.path.join(d.data, "filler")
    try:
        d.start()
        sid = upload_box(d)
        slow = d.submit(sid, width=96, height=96, settings=dict(SMALL), outputs=["png"])
        d.wait_phase(slow["id"], "gathering", timeout=120)
        queued = [d.submit(sid, width=8, height=8, settings=dict(TINY, seed=k),
                           outputs=["png"])["id"] for k in range(2)]
        ids = [slow["id"]] + queued
        with open(filler, "ab", buffering=0) as f:  # every last block
            while True:
                try:
                    f.write(b"\0" * 4096)
                except OSError:
                    break
        st = os.statvfs(d.data)
        log("filled: %d bytes free" % (st.f_bavail * st.f_frsize))
        # The slow job ends (its output cannot be written) and the worker tries to record it,
        # then the others; every write meets the full disk.
        deadline = time.time() + scaled(120)
        while time.time() < deadline and "disk is full" not in d.log() and \
                "could not be recorded" not in d.log():
            time.sleep(0.2)
        time.sleep(2)
        check(d.get("/livez").status == 200, "/livez on the full disk")
        states = {i: d.job(i)["state"] for i in ids}
        log("on the full disk: %s" % states)
        os.remove(filler)
        t0 = time.time()
        done = {}
        while time.time() < t0 + 90 and len(done) < len(ids):
            for i in ids:
                j = d.job(i)
                if j["state"] in ("completed", "failed", "canceled"):
                    done[i] = j
            time.sleep(0.2)
        check(len(done) == len(ids), "jobs stuck after space returned: %s" %
              {i: d.job(i)["state"] for i in ids})
        # The running job met the full disk with its output too: it fails insufficient_storage
        # (as in reliability_disk_full), recorded once the database can be written; the queued
        # ones run.
        s = done[slow["id"]]
        check(s["state"] == "completed" or s["error"]["code"] == "insufficient_storage",
              "the running job: %s" % s)
        for i in queued:
            check(done[i]["state"] == "completed", "job %s after space returned: %s" % (i, done[i]))
        log("all %d jobs ended %.1f s after space returned: %s" %
            (len(ids), time.time() - t0, [done[i]["state"] for i in ids]))
        check("could not be recorded" in d.log() or "not recorded" in d.log(),
              "no database write met the full disk (the fault was not injected)")
        # The database agrees (a restart sees the same states).
        d.stop()
        d.start()
        for i in ids:
            check(d.job(i)["state"] == done[i]["state"], "after a restart: %s" % d.job(i))
    finally:
        d.stop()
        umount_data(d)


@test
def test_job_budget(make, source):
    """Each job's bake and gather work and its memory are estimated from its settings and the
    scene; over --max-job-work or --max-job-memory it is refused with 422 naming the setting to
    lower. A job over --max-job-seconds fails job_timeout."""
    d = make(["--workers", "1", "--max-job-work", "2G", "--max-job-memory", "1G"]).start()
    sid = upload_box(d)
    ok = d.submit(sid, width=16, height=16, settings=TINY, outputs=["png"])
    est = ok.get("estimate")
    check(est and est["work"] > 0 and est["memory_bytes"] > 0, "no estimate in the view: %s" % ok)
    bigger = d.submit(sid, width=32, height=32, settings=dict(TINY, surfel_count=4000),
                      outputs=["png"])["estimate"]
    check(bigger["work"] > est["work"] and bigger["memory_bytes"] > est["memory_bytes"],
          "the estimate does not grow with the job: %s vs %s" % (bigger, est))
    for settings, where in (({"surfel_count": 50000000}, "surfel_count"),
                            ({"bounces": 100, "surfel_count": 600000}, "bounces"),
                            ({"direct_samples": 4096, "surfel_count": 300000}, "direct_samples"),
                            ({"spp": 256}, "spp")):
        r = d.post_json("/v1/jobs", {"scene": sid, "settings": settings})
        e = check_error(r, 422, "limit_exceeded", where)
        check("--max-job-" in e["message"] and where in e["message"], "message: %s" % e)
    r = d.post_json("/v1/jobs", {"scene": sid, "settings": {"surfel_count": 20000000}})
    e = check_error(r, 422, "limit_exceeded", "surfel_count")
    check("memory" in e["message"], "a memory refusal says so: %s" % e)
    r = d.curl("/v1/render?surfel_count=50000000", method="POST", data=scenes.box_glb(),
               content_type="model/gltf-binary")
    check_error(r, 422, "limit_exceeded", "surfel_count")
    # The defaults are within the default limits.
    z = make([], "defaults").start()
    zid = upload_box(z)
    check(z.post_json("/v1/jobs", {"scene": zid}).status == 202, "a default job refused")
    # Wall-clock limit.
    t = make(["--workers", "1", "--threads", "1", "--max-job-seconds", "1"], "timeout").start()
    tid = upload_box(t)
    j = t.wait_job(t.submit(tid, width=128, height=128, settings=SMALL)["id"], timeout=60)
    check(j["state"] == "failed" and j["error"]["code"] == "job_timeout" and
          "--max-job-seconds" in j["error"]["message"], "a job over the time limit: %s" % j)
    quick = t.wait_job(t.submit(tid, width=8, height=8, settings=TINY)["id"])
    check(quick["state"] == "completed", "a quick job under the limit: %s" % quick)


def open_stream(port, job, source="127.0.0.1"):
    """Opens /events for a job from a source address; returns (socket, status, first bytes)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=10, source_address=(source, 0))
    s.sendall(b"GET /v1/jobs/%s/events HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n\r\n" %
              (job.encode(), port))
    buf = b""
    while b"\r\n\r\n" not in buf:
        c = s.recv(65536)
        if not c:
            break
        buf += c
    status = int(buf.split(b" ", 2)[1]) if buf.startswith(b"HTTP/1.1 ") else 0
    return s, status, buf


@test
def test_event_streams(make, source):
    """Event streams hold an HTTP thread each: one client may hold --max-streams-per-client of
    them and all clients --max-event-streams; more get 429 too_many_streams, /livez still
    answers, and a closed stream frees its slot."""
    d = make(["--workers", "1", "--threads", "1", "--max-event-streams", "12",
              "--max-streams-per-client", "8"]).start()
    sid = upload_box(d)
    # The blocker must outlast the whole test (it is canceled at the end): a job that finished
    # early let the streamed job complete, its streams end and free their slots (a fresh-clone
    # run admitted a 13th stream).
    blocker = d.submit(sid, width=200, height=200, outputs=["png"],
                       settings={"method": "pathtrace", "spp": 256, "bounces": 4})["id"]
    waiting = d.submit(sid, width=8, height=8, settings=TINY, outputs=["png"])["id"]
    mine = []
    for _ in range(8):
        s, status, head = open_stream(d.port, waiting)
        check(status == 200 and b"text/event-stream" in head, "stream: %r" % head[:200])
        mine.append(s)
    s, status, head = open_stream(d.port, waiting)
    rest = head
    try:
        rest += s.recv(4096)
    except OSError:
        pass
    check(status == 429 and b"too_many_streams" in rest and b"--max-streams-per-client" in rest,
          "a 9th stream from one client: %r" % rest[:300])
    check(b"retry-after" in head.lower(), "429 without Retry-After: %r" % head[:300])
    s.close()
    check(d.get("/livez").status == 200, "/livez with 8 streams open")
    # Another client address has its own share, up to the total of 12.
    others = []
    for _ in range(4):
        s, status, head = open_stream(d.port, waiting, "127.0.0.2")
        check(status == 200, "a stream from 127.0.0.2: %r" % head[:200])
        others.append(s)
    s, status, head = open_stream(d.port, waiting, "127.0.0.3")
    rest = head
    try:
        rest += s.recv(4096)
    except OSError:
        pass
    check(status == 429 and b"--max-event-streams" in rest, "a 13th stream: %r" % rest[:300])
    s.close()
    # Closing streams gives their slots back (the server notices at its next write, <= 0.2 s).
    for s in mine[:2]:
        s.close()
    deadline = time.time() + scaled(10)
    while True:
        s, status, head = open_stream(d.port, waiting)
        if status == 200:
            mine.append(s)
            break
        s.close()
        check(time.time() < deadline, "no slot freed by closing two streams")
        time.sleep(0.2)
    for s in mine[2:] + others:
        s.close()
    d.curl("/v1/jobs/%s/cancel" % blocker, method="POST")
    j = d.wait_job(waiting)
    check(j["state"] == "completed", "the streamed job: %s" % j)


if __name__ == "__main__":
    main(TESTS)
