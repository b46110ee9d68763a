#!/usr/bin/env python3
"""Issue 18 item 1 at small scale: what the event-driven transport (--http-transport=asio)
promises about connections. Each test starts the real daemon on 127.0.0.1 and is one CTest test
(`server.connections_NAME`); run one by hand with
  python3 tests/server/test_connections.py --pbgid build/server/pbgid --source . NAME
The 2,000 slow clients + 1,000 streams run is tests/server/bench_connections.py (figures in
docs/reliability.md, "Connections")."""
import asyncio
import json
import os
import socket
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_connections as bc  # noqa: E402
import scenes  # noqa: E402
from harness import check, log, main  # noqa: E402

TESTS = {}


def test(fn):
    TESTS[fn.__name__[5:]] = fn
    return fn


def threads_of(pid):
    return bc.sample(pid)[0]


def read_answer(s, timeout):
    """What the daemon sent before closing (b"" on a bare close or reset), or None when it
    still holds the connection open after `timeout` seconds."""
    s.settimeout(timeout)
    got = b""
    try:
        while True:
            c = s.recv(4096)
            if not c:
                return got
            got += c
    except socket.timeout:
        return None if not got else got
    except ConnectionResetError:
        return got


@test
def test_slow_and_streams(make, source):
    """300 slow-header clients and 200 event streams (above the old transport's 256-thread
    cap, where both took /livez down) from 16 addresses: every /livez probe answers 200 within
    2 s, a job submitted meanwhile completes, every stream sees its job's terminal event, and
    the daemon holds the 500 connections with fewer than 100 threads (no thread each)."""
    d = make(["--workers", "1"]).start()
    a = type("Args", (), dict(slow=300, streams=200, sources=16, byte_every=1.0, duration=6.0,
                              events_share=10, blocker_size=96, job_timeout=120.0,
                              goal_p99_ms=2000.0))()
    r = asyncio.run(bc.run(a, d))
    log(json.dumps(r))
    check(r["livez_failed"] == 0 and r["livez_max_ms"] < 2000,
          "/livez failed %d of %d probes, worst %.0f ms" % (r["livez_failed"], r["livez_probes"],
                                                            r["livez_max_ms"]))
    check(r["held_at_end"]["slow"] >= 280, "slow clients held: %s" % r["held_at_end"])
    check(r["sse_status"].get(200, 0) == 200, "streams admitted: %s" % r["sse_status"])
    check(r["sse_terminal"] == 200, "streams that saw the terminal event: %d" % r["sse_terminal"])
    check(all(s == "completed" for s in r["jobs"].values()), "jobs: %s" % r["jobs"])
    check(r["threads"]["peak"] < 100, "threads with 500 connections: %s" % r["threads"])
    check(d.get("/livez").status == 200, "daemon died")
    log("SLOW AND STREAMS: 300 slow + 200 streams: /livez p50 %.1f ms p99 %.1f ms worst %.1f ms "
        "(%d probes); threads %s; RSS %s MiB" % (r["livez_p50_ms"], r["livez_p99_ms"],
                                                r["livez_max_ms"], r["livez_probes"],
                                                r["threads"], r["rss_mib"]))


@test
def test_head_deadline(make, source):
    """A head that dribbles in past --head-timeout gets 408 and is closed, however steadily it
    sends; a slow body gets 408 past its own deadline; a prompt request on the next connection
    is served."""
    d = make(["--head-timeout", "2"]).start()
    s = socket.create_connection(("127.0.0.1", d.port), timeout=5)
    head = b"GET /livez HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nX-Slow: " % d.port
    t0 = time.time()
    answer = None
    for i in range(40):  # a byte every 0.25 s: 10 s of head unless the deadline cuts it
        try:
            s.send(head[i:i + 1] if i < len(head) else b"a")
        except OSError:
            break
        answer = read_answer(s, 0.25)
        if answer is not None:
            break
    head_took = took = time.time() - t0
    s.close()
    check(answer is not None and 1.5 < took < 6, "slow head: %r after %.1f s" % (answer, took))
    check(answer.startswith(b"HTTP/1.1 408") and b"request_timeout" in answer,
          "slow head answered %r" % answer[:200])
    # A body: 1,000 bytes announced, a byte every 0.25 s (2 s + 1,000 B at 16 KiB/s allowed).
    s = socket.create_connection(("127.0.0.1", d.port), timeout=5)
    s.sendall(b"POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nContent-Type: application/json"
              b"\r\nContent-Length: 1000\r\n\r\n" % d.port)
    t0 = time.time()
    answer = None
    for i in range(40):
        try:
            s.send(b" ")
        except OSError:
            break
        answer = read_answer(s, 0.25)
        if answer is not None:
            break
    took = time.time() - t0
    s.close()
    check(answer is not None and 1.5 < took < 6 and answer.startswith(b"HTTP/1.1 408"),
          "slow body: %r after %.1f s" % (answer and answer[:200], took))
    check(d.get("/livez").status == 200, "/livez after the slow clients")
    log("HEAD DEADLINE: --head-timeout 2: a dribbled head got 408 after %.1f s, a dribbled body "
        "408 after %.1f s" % (head_took, took))


@test
def test_per_client_cap(make, source):
    """--max-connections-per-client 8: a ninth connection from one address is answered 429
    too_many_connections and closed, while another address and /livez are served; closing one
    of the eight lets the next in."""
    d = make(["--max-connections-per-client", "8"]).start()
    held = [socket.create_connection(("127.0.0.1", d.port), timeout=5,
                                     source_address=("127.0.0.5", 0)) for _ in range(8)]
    time.sleep(0.3)
    extra = socket.create_connection(("127.0.0.1", d.port), timeout=5,
                                     source_address=("127.0.0.5", 0))
    answer = read_answer(extra, 3)
    extra.close()
    check(answer is not None, "a ninth connection from 127.0.0.5 was held open")
    check(answer == b"" or (answer.startswith(b"HTTP/1.1 429") and b"too_many_connections" in
                            answer), "the ninth connection got %r" % answer[:300])
    other = socket.create_connection(("127.0.0.1", d.port), timeout=5,
                                     source_address=("127.0.0.6", 0))
    other.sendall(b"GET /livez HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nConnection: close\r\n\r\n"
                  % d.port)
    got = read_answer(other, 5)
    other.close()
    check(got and got.startswith(b"HTTP/1.1 200"), "another address: %r" % got)
    check(d.get("/livez").status == 200, "/livez with one client at its cap")
    held.pop().close()
    time.sleep(0.3)
    s = socket.create_connection(("127.0.0.1", d.port), timeout=5,
                                 source_address=("127.0.0.5", 0))
    s.sendall(b"GET /livez HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nConnection: close\r\n\r\n" % d.port)
    got = read_answer(s, 5)
    s.close()
    check(got and got.startswith(b"HTTP/1.1 200"), "after one closed: %r" % got)
    for h in held:
        h.close()
    log("PER-CLIENT CAP: 8 held from 127.0.0.5, the 9th got %r; 127.0.0.6 served" %
        answer[:40])


if __name__ == "__main__":
    main(TESTS)
