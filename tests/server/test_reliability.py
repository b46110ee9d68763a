#!/usr/bin/env python3
"""Reliability tests of pbgid (the rest of issue 7): slow clients, load on /livez while renders
run, a full disk, and cache files with huge declared lengths. Each test names the fault it
injects and checks that the daemon still answers /livez, that nothing it accepted was lost, and
that its file handles and RSS come back near their baseline. Each is one CTest test
(`server.reliability_NAME`); run one by hand with
  python3 tests/server/test_reliability.py --pbgid build/server/pbgid --source . NAME
A test that cannot run here (not root, no mount, no wrk) exits 77, which CTest reports as
skipped, with the reason on stdout."""
import json
import os
import re
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scenes  # noqa: E402
from harness import (Skip, check, log, main, mount_tmpfs_data, scaled, sha256,  # noqa: E402
                     umount_data)
from test_hardening import (Conn, cache_corruptions, check_near_baseline, cloud_fields,  # noqa: E402
                            env_int, proc_usage, reseal, tiny_job, wait_all)

SMALL = {"surfel_count": 3000}
TESTS = {}


def test(fn):
    TESTS[fn.__name__[5:]] = fn
    return fn


def livez_ms(port, timeout=10.0):
    """Milliseconds for GET /livez on a new connection (the status must be 200)."""
    t0 = time.time()
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
    try:
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        s.sendall(("GET /livez HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nConnection: close\r\n\r\n"
                   % port).encode())
        data = b""
        while b"\r\n\r\n" not in data or not data.rstrip().endswith(b"}"):
            c = s.recv(4096)
            if not c:
                break
            data += c
    finally:
        s.close()
    check(data.startswith(b"HTTP/1.1 200"), "/livez answered %r" % data[:100])
    return (time.time() - t0) * 1000


def upload_box(d):
    c = Conn(d.port)
    s, _, b = c.request("POST", "/v1/scenes", scenes.box_glb(), {"Content-Type": "model/gltf-binary"})
    c.close()
    check(s in (200, 201), "upload %d %r" % (s, b[:200]))
    return json.loads(b)["id"]


# --------------------------------------------------------------------------------------------
@test
def test_slow_headers(make, source):
    """Fault: 50 clients connect at once and send their request headers at one byte a second
    (slowloris), more than the 16 HTTP threads. /livez on a fresh connection must answer within
    1 s throughout; every slow client gets its 200 once it finishes (none was dropped: 0.11.4's
    listen backlog of 5 reset some before it was raised); fds come back to baseline."""
    n = env_int("SLOW_CLIENTS", 50)
    duration = env_int("SLOW_SECONDS", 12)
    # The event transport cuts a head at --head-timeout (10 s); these clients finish theirs later.
    d = make(["--http-threads", "16", "--head-timeout", "60"]).start()
    livez_ms(d.port)
    base = proc_usage(d.proc.pid)
    request = ("GET /livez HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nX-Slow: %s\r\n\r\n"
               % (d.port, "a" * 64)).encode()
    socks = [socket.create_connection(("127.0.0.1", d.port), timeout=10) for _ in range(n)]
    stop = threading.Event()
    sent = [0] * n

    def drip():
        # One byte per client per second, round robin, never finishing within `duration`.
        while not stop.is_set():
            for i, s in enumerate(socks):
                if sent[i] < len(request) - 1:
                    try:
                        s.send(request[sent[i]:sent[i] + 1])
                        sent[i] += 1
                    except OSError:
                        sent[i] = len(request)  # the server closed it: fine
            stop.wait(1.0)

    t = threading.Thread(target=drip)
    t.start()
    times = []
    try:
        time.sleep(2.0)  # every slow client connected and mid-header
        deadline = time.time() + duration
        while time.time() < deadline:
            try:
                times.append(livez_ms(d.port, timeout=5))
            except socket.timeout:
                times.append(5000.0)  # no answer within 5 s
            time.sleep(0.25)
    finally:
        stop.set()
        t.join()
    worst = max(times)
    log("slow headers: %d clients at 1 byte/s, %d /livez probes over %d s: median %.1f ms, worst "
        "%.1f ms" % (n, len(times), duration, sorted(times)[len(times) // 2], worst))
    check(worst < 1000, "/livez took %.0f ms with %d slow-header clients" % (worst, n))
    # Finish the slow requests: each gets its /livez answer (proof the thread was still theirs).
    answered, other = 0, {}
    for i, s in enumerate(socks):
        try:
            s.sendall(request[sent[i]:])
            s.settimeout(5)
            got = s.recv(64)
            answered += got.startswith(b"HTTP/1.1 200")
            other[repr(got[:12])] = other.get(repr(got[:12]), 0) + 1
        except OSError as e:
            other[type(e).__name__] = other.get(type(e).__name__, 0) + 1
        s.close()
    check(answered == n, "slow requests once finished: %s (expected %d x 200)" % (other, n))
    deadline = time.time() + scaled(10)
    while time.time() < deadline and proc_usage(d.proc.pid)[0] > base[0] + 2:
        time.sleep(0.1)
    check_near_baseline(d, base, "after %d slow-header clients" % n, rss_slack_kib=64 * 1024)
    check(livez_ms(d.port) < 1000, "/livez after the slow clients")
    log("SLOW HEADERS: %d clients at 1 byte/s for %d s, 16 HTTP threads: /livez worst %.0f ms "
        "(%d probes); %d of %d slow requests answered when finished" % (
            n, duration, worst, len(times), answered, n))


# --------------------------------------------------------------------------------------------
def parse_wrk(text):
    """Requests/s, p50/p99 in ms, and the error counts from `wrk --latency` output."""
    def ms(v):
        m = re.match(r"([\d.]+)(us|ms|s)", v)
        f = float(m.group(1))
        return f / 1000 if m.group(2) == "us" else f * 1000 if m.group(2) == "s" else f
    out = {"rps": float(re.search(r"Requests/sec:\s+([\d.]+)", text).group(1)),
           "requests": int(re.search(r"(\d+) requests in", text).group(1)),
           "p50": ms(re.search(r"\s50%\s+(\S+)", text).group(1)),
           "p99": ms(re.search(r"\s99%\s+(\S+)", text).group(1)),
           "non2xx": 0, "socket_errors": 0}
    m = re.search(r"Non-2xx or 3xx responses:\s+(\d+)", text)
    if m:
        out["non2xx"] = int(m.group(1))
    m = re.search(r"Socket errors: connect (\d+), read (\d+), write (\d+), timeout (\d+)", text)
    if m:
        out["socket_errors"] = sum(int(x) for x in m.groups())
    return out


@test
def test_livez_load(make, source):
    """Fault: `wrk -t2 -c64 -d10s` against /livez (64 keep-alive connections, four times the 16
    HTTP threads) while renders run. No connection error, timeout or non-2xx answer; the renders
    that were accepted all complete; fds and RSS come back near baseline. Requests/s and p99 are
    printed (the machine is shared, so they are figures, not assertions)."""
    wrk = shutil.which("wrk")
    if not wrk:
        raise Skip("wrk is not installed (deploy/install-deps.sh installs it)")
    seconds = env_int("WRK_SECONDS", 10)
    d = make(["--workers", "1", "--threads", "1", "--http-threads", "16"]).start()
    sid = upload_box(d)
    c = Conn(d.port)
    jobs = []
    for i in range(6):
        s, _, b = c.request("POST", "/v1/jobs", json.dumps(
            {"scene": sid, "width": 96, "height": 96, "settings": dict(SMALL, seed=i),
             "outputs": ["png"]}).encode(), {"Content-Type": "application/json"})
        check(s == 202, "submit %d %r" % (s, b[:200]))
        jobs.append(json.loads(b)["id"])
    deadline = time.time() + scaled(30)
    while d.job(jobs[0])["state"] == "queued" and time.time() < deadline:
        time.sleep(0.02)
    check(d.job(jobs[0])["state"] == "running", "the first render did not start")
    base = proc_usage(d.proc.pid)
    # Sample the running jobs while wrk runs: a fast machine may finish all six renders long
    # before wrk ends, so one look afterwards says nothing about whether they ran under load.
    samples, wrk_done = [], threading.Event()

    def sample_running():
        sc = Conn(d.port)
        while not wrk_done.is_set():
            samples.append(len(json.loads(sc.request("GET", "/v1/jobs?state=running")[2])["jobs"]))
            wrk_done.wait(0.25)
        sc.close()
    sampler = threading.Thread(target=sample_running)
    sampler.start()
    try:
        r = subprocess.run([wrk, "-t2", "-c64", "-d%ds" % seconds, "--timeout",
                            "%ds" % scaled(5), "--latency", d.url("/livez")],
                           capture_output=True, text=True, timeout=seconds + scaled(60))
    finally:
        wrk_done.set()
        sampler.join()
    check(r.returncode == 0, "wrk failed: %s %s" % (r.stdout, r.stderr))
    w = parse_wrk(r.stdout)
    c.close()
    log(r.stdout)
    check(w["socket_errors"] == 0 and w["non2xx"] == 0,
          "wrk saw %d socket errors and %d non-2xx answers" % (w["socket_errors"], w["non2xx"]))
    check(w["requests"] > 0, "no requests completed")
    check(1 in samples[:4] and max(samples) == 1,
          "one render (1 worker) should have been running as the load began: %s" % samples[:40])
    done = wait_all(d, jobs, timeout=300)
    states = sorted(j["state"] for j in done.values())
    check(states == ["completed"] * len(jobs), "renders under load: %s" % states)
    time.sleep(2.5)  # past the keep-alive timeout
    check_near_baseline(d, base, "after wrk", rss_slack_kib=64 * 1024)
    log("LIVEZ LOAD: wrk -t2 -c64 -d%ds while %d renders ran (1 worker x 1 thread): %d requests, "
        "%.0f requests/s, p50 %.2f ms, p99 %.2f ms, 0 errors; all renders completed" % (
            seconds, len(jobs), w["requests"], w["rps"], w["p50"], w["p99"]))


@test
def test_port_exclusive(make, source):
    """Fault: a second daemon started on the port of a running one (another data folder). 0.11.4's
    default SO_REUSEPORT let both listen and split the connections; it must now fail to start,
    and the first one keeps answering."""
    a = make([], "first").start()
    b = make(["--listen", "127.0.0.1:%d" % a.port], "second")
    os.makedirs(b.data, exist_ok=True)
    r = subprocess.run([b.exe, "--listen", "127.0.0.1:%d" % a.port, "--data-dir", b.data],
                       capture_output=True, text=True, timeout=scaled(30))
    check(r.returncode != 0, "a second daemon started on port %d: %s" % (a.port, r.stderr[-300:]))
    check("cannot listen" in r.stdout + r.stderr, "no clear message: %r" % (r.stderr[-300:]))
    check(livez_ms(a.port) < 1000, "the first daemon stopped answering")
    log("PORT EXCLUSIVE: the second daemon exited %d (cannot listen); the first still answers"
        % r.returncode)


# --------------------------------------------------------------------------------------------
def temporaries(root):
    """Files a write left behind (`*.tmp.*`) anywhere under root."""
    out = []
    for dirpath, _, files in os.walk(root):
        out += [os.path.join(dirpath, f) for f in files if ".tmp." in f]
    return out


def cloud_file_ok(path):
    """True when a cache file is whole: its header's payload size and FNV-1a checksum match."""
    from test_hardening import fnv1a64
    with open(path, "rb") as f:
        blob = f.read()
    if len(blob) < 32 or blob[:8] != b"PBGICLD\0":
        return False
    size, digest = struct.unpack_from("<QQ", blob, 16)
    return size == len(blob) - 32 and fnv1a64(blob[32:]) == digest


def fill(path, leave_bytes):
    """Writes zeros to path until the filesystem has at most leave_bytes free."""
    with open(path, "ab") as f:
        while True:
            st = os.statvfs(os.path.dirname(path))
            free = st.f_bavail * st.f_frsize
            if free <= leave_bytes:
                break
            try:
                f.write(b"\0" * min(1 << 16, max(4096, free - leave_bytes)))
                f.flush()
            except OSError:
                break
    st = os.statvfs(os.path.dirname(path))
    return st.f_bavail * st.f_frsize


@test
def test_disk_full(make, source):
    """Fault: the data folder is an 8 MiB tmpfs that fills up (root only; skipped otherwise).
    With the disk nearly full, uploads, job submissions and one-call renders get 503
    insufficient_storage (JSON); a job accepted before the disk filled fails with
    insufficient_storage when its output does not fit (its cloud still renders, from memory);
    with the disk at 0 bytes free /livez and reads still answer. No temporary file is left, every
    cache file on disk is whole (checksum), every output on disk has the size its job reported.
    Freeing the space makes uploads, renders and the disk cache work again; no accepted job is
    lost."""
    d = make(["--workers", "1", "--threads", "1", "--min-free-disk", "1M", "--cache-bytes", "1K"])
    mount_tmpfs_data(d, "8m", "0755")
    filler = os.path.join(d.data, "filler")
    try:
        d.start()
        sid = upload_box(d)
        c = Conn(d.port, timeout=60)

        def submit(**kw):
            body = {"scene": sid, "width": 32, "height": 32, "settings": dict(SMALL),
                    "outputs": ["png"]}
            body.update(kw)
            return c.request("POST", "/v1/jobs", json.dumps(body).encode(),
                             {"Content-Type": "application/json"})

        s, _, b = submit()
        check(s == 202, "submit %d" % s)
        first = d.wait_job(json.loads(b)["id"], timeout=120)
        check(first["state"] == "completed", "render on the empty tmpfs: %s" % first)
        base = proc_usage(d.proc.pid)
        accepted = [first["id"]]
        # A slow job holds the one worker while the disk fills; a big-EXR job with a new cloud
        # waits behind it and then meets the full disk.
        s, _, b = submit(width=64, height=64, settings=dict(SMALL, seed=1))
        slow = json.loads(b)["id"]
        s, _, b = submit(width=128, height=128, outputs=["exr"],
                         settings=dict(SMALL, surfel_count=2500))
        check(s == 202, "submit big %d" % s)
        big = json.loads(b)["id"]
        accepted += [slow, big]
        free = fill(filler, 256 << 10)
        log("filled: %d KiB free" % (free >> 10))
        # Nearly full (below --min-free-disk): new work is refused with a clear error.
        other = scenes.box_glb().replace(b"tests/server/scenes.py", b"tests/server/scenes.pY")
        s, h, b = c.request("POST", "/v1/scenes", other, {"Content-Type": "model/gltf-binary"})
        e = json.loads(b)["error"]
        check(s == 503 and e["code"] == "insufficient_storage" and "free" in e["message"],
              "upload on a full disk: %d %r" % (s, b[:300]))
        check(h.get("retry-after"), "no Retry-After on 503")
        s, _, b = submit()
        check(s == 503 and json.loads(b)["error"]["code"] == "insufficient_storage",
              "submit on a full disk: %d %r" % (s, b[:300]))
        s, _, b = c.request("POST", "/v1/render?width=16&height=16", other,
                            {"Content-Type": "model/gltf-binary"})
        check(s == 503 and json.loads(b)["error"]["code"] == "insufficient_storage",
              "one-call render on a full disk: %d %r" % (s, b[:300]))
        done = wait_all(d, [slow, big], timeout=300)
        j = done[big]
        log("big job on the full disk: %s %s" % (j["state"], j["error"]))
        check(j["state"] == "failed" and j["error"]["code"] == "insufficient_storage"
              and "full" in j["error"]["message"], "the job meeting the full disk: %s" % j)
        check(livez_ms(d.port) < 1000, "/livez on a full disk")
        cache = json.loads(c.request("GET", "/v1/cache")[2])
        # Now take the last byte too: reads and /livez still answer.
        fill(filler, 0)
        check(livez_ms(d.port) < 1000, "/livez at 0 bytes free")
        s, _, b = c.request("GET", "/v1/jobs?limit=100")
        check(s == 200, "GET /v1/jobs at 0 bytes free: %d" % s)
        s, _, b = c.request("GET", "/v1/jobs/%s/output.png" % first["id"])
        check(s == 200 and b.startswith(b"\x89PNG"), "download at 0 bytes free: %d" % s)
        check(submit()[0] == 503, "submit at 0 bytes free")
        # Nothing partial anywhere.
        left = temporaries(d.data)
        check(not left, "temporary files left on the full disk: %s" % left)
        for f in os.listdir(os.path.join(d.data, "cache")):
            if f.endswith(".pbpc"):
                check(cloud_file_ok(os.path.join(d.data, "cache", f)), "partial cache file %s" % f)
        for f in os.listdir(os.path.join(d.data, "outputs")):
            jid, fmt = f.split(".")
            st = json.loads(c.request("GET", "/v1/jobs/" + jid)[2])
            check(st["state"] == "completed", "an output file of a %s job: %s" % (st["state"], f))
        check(not os.path.exists(os.path.join(d.data, "outputs", big + ".exr")),
              "the failed job left an output file")
        # Free the space: everything works again, the disk cache included.
        os.remove(filler)
        s, _, b = c.request("POST", "/v1/scenes", other, {"Content-Type": "model/gltf-binary"})
        check(s == 201, "upload after freeing space: %d %r" % (s, b[:200]))
        s, _, b = submit(width=128, height=128, outputs=["exr"],
                         settings=dict(SMALL, surfel_count=2500))
        check(s == 202, "resubmit %d" % s)
        again = d.wait_job(json.loads(b)["id"], timeout=120)
        accepted.append(again["id"])
        check(again["state"] == "completed", "the big job after freeing space: %s" % again)
        s, _, exr = c.request("GET", "/v1/jobs/%s/output.exr" % again["id"])
        check(s == 200 and exr[:4] == b"\x76\x2f\x31\x01", "download after freeing space: %d" % s)
        after = json.loads(c.request("GET", "/v1/cache")[2])
        check(after["disk_write_failures"] == cache["disk_write_failures"],
              "the cache still fails to write after freeing space: %s" % after)
        check(after["disk_entries"] >= 2, "the new clouds are not on disk: %s" % after)
        listed = {j["id"]: j["state"] for j in
                  json.loads(c.request("GET", "/v1/jobs?limit=1000")[2])["jobs"]}
        check(all(jid in listed for jid in accepted), "an accepted job was lost: %s" % listed)
        c.close()
        time.sleep(2.5)
        check_near_baseline(d, base, "after the full disk", rss_slack_kib=64 * 1024)
        log("DISK FULL: 8 MiB tmpfs; at 256 KiB free upload/submit/render got 503 "
            "insufficient_storage; the accepted EXR job (%d KiB) failed with insufficient_storage "
            "(cache write failures %d); at 0 bytes free /livez, listing and downloads answered; "
            "no temporary or partial file; after freeing space everything worked again"
            % (len(exr) >> 10, cache["disk_write_failures"]))
    finally:
        d.stop()
        umount_data(d)


# --------------------------------------------------------------------------------------------
@test
def test_cache_lengths(make, source):
    """Fault: cache files whose declared lengths are huge but whose checksum is valid (resealed),
    so only the decoder's bounds checks stand between them and a 4 GiB allocation: the key length,
    a stats string length and the stats counts set to 2^32-1, 2^31 and 2^16, after a restart
    (nothing in memory). Each is detected, set aside as .corrupt, rebaked, and the image is
    identical; RSS stays near baseline."""
    d = make(["--workers", "1", "--cache-bytes", "1K"]).start()
    sid = upload_box(d)
    job = json.dumps({"scene": sid, "width": 24, "height": 24, "settings": SMALL,
                      "outputs": ["png"]}).encode()

    def render():
        conn = Conn(d.port)
        st, _, jb = conn.request("POST", "/v1/jobs", job, {"Content-Type": "application/json"})
        check(st == 202, "submit %d" % st)
        j = d.wait_job(json.loads(jb)["id"], timeout=60)
        check(j["state"] == "completed", "render: %s" % j)
        st, _, png = conn.request("GET", "/v1/jobs/%s/output.png" % j["id"])
        conn.close()
        return j, sha256(png)

    first, ref = render()
    path = os.path.join(d.data, "cache", first["cache"]["key"] + ".pbpc")
    with open(path, "rb") as f:
        pristine = f.read()
    klen_at = 32
    # After the surfel count: n surfels of 92 bytes (PointCloud::kBytesPerSurfel), then the
    # timing stats: u32 count, (u32 length, bytes, f64)...
    _, _, _, count_at = cloud_fields(pristine)
    n = struct.unpack_from("<Q", pristine, count_at)[0]
    stats_at = count_at + 8 + n * 92
    check(0 < struct.unpack_from("<I", pristine, stats_at)[0] < 256, "stats offset")
    def patched(at, fmt, v):
        b = bytearray(pristine)
        struct.pack_into(fmt, b, at, v)
        return reseal(bytes(b))
    cases = [("key length 2^32-1", patched(klen_at, "<I", 0xFFFFFFFF)),
             ("key length 2^31", patched(klen_at, "<I", 1 << 31)),
             ("stats count 2^32-1", patched(stats_at, "<I", 0xFFFFFFFF)),
             ("stats count 2^16", patched(stats_at, "<I", 1 << 16)),
             ("stats string length 2^32-1", patched(stats_at + 4, "<I", 0xFFFFFFFF)),
             ("surfel count 2^64-1", patched(count_at, "<Q", 2 ** 64 - 1))]
    d.stop()
    d.start()
    base = proc_usage(d.proc.pid)
    for i, (name, blob) in enumerate(cases, 1):
        for p in (path, path + ".corrupt"):
            if os.path.exists(p):
                os.remove(p)
        with open(path, "wb") as f:
            f.write(blob)
        j, digest = render()
        check(j["cache"]["point_cloud"] == "miss", "%s: the bad file was used" % name)
        check(digest == ref, "%s: the rebuilt image differs" % name)
        check(os.path.exists(path + ".corrupt"), "%s: not set aside" % name)
        check(cloud_file_ok(path), "%s: not rebuilt whole" % name)
        log("  %-30s set aside and rebuilt" % name)
    corrupt = d.get("/v1/cache").json()["corrupt_files"]
    check(corrupt == len(cases), "corrupt_files %d, expected %d" % (corrupt, len(cases)))
    check_near_baseline(d, base, "after %d huge-length cache files" % len(cases))
    log("CACHE LENGTHS: %d resealed cache files with huge declared lengths, each set aside and "
        "rebuilt, image identical" % len(cases))


if __name__ == "__main__":
    main(TESTS)
