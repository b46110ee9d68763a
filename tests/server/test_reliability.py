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
from harness import Skip, check, log, main, sha256  # noqa: E402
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
    """Fault: 50 clients send their request headers at one byte a second (slowloris), more than
    the 16 HTTP threads. /livez on a fresh connection must answer within 1 s throughout, the slow
    clients still get their answers (or a timeout), and fds come back to baseline once they go."""
    n = env_int("SLOW_CLIENTS", 50)
    duration = env_int("SLOW_SECONDS", 12)
    d = make(["--http-threads", "16"]).start()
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
    t_stop = time.time()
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
            log("  client %d: %s after sending %d bytes, %.1f s after the drip stopped" % (i, type(e).__name__, sent[i], time.time() - t_stop))
        s.close()
    log("slow requests once finished: %s" % other)
    deadline = time.time() + 10
    while time.time() < deadline and proc_usage(d.proc.pid)[0] > base[0] + 2:
        time.sleep(0.1)
    check_near_baseline(d, base, "after %d slow-header clients" % n, rss_slack_kib=64 * 1024)
    check(livez_ms(d.port) < 1000, "/livez after the slow clients")
    log("SLOW HEADERS: %d clients at 1 byte/s for %d s, 16 HTTP threads: /livez worst %.0f ms "
        "(%d probes); %d of %d slow requests answered when finished" % (
            n, duration, worst, len(times), answered, n))


if __name__ == "__main__":
    main(TESTS)
