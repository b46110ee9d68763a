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
from harness import check, log, main, parse_raw, scaled  # noqa: E402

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
    the daemon holds the 500 connections with fewer than 100 threads (no thread each).
    Under PBGI_TEST_TIME_SCALE (TSan) the waits and the 2 s grow by the factor, and the handler
    pool grows (requests wait past its 50 ms grow delay on a starved CPU), so the thread bound
    there is the claim itself: fewer threads than connections; and the slow clients all held
    at once at some point, none refused (at the end many are reconnecting after their 408)."""
    d = make(["--workers", "1"]).start()
    a = type("Args", (), dict(slow=300, streams=200, sources=16, byte_every=1.0, duration=6.0,
                              events_share=10, blocker_size=96, job_timeout=scaled(120.0),
                              goal_p99_ms=scaled(2000.0), probe_timeout=scaled(5.0)))()
    r = asyncio.run(bc.run(a, d))
    log(json.dumps(r))
    check(r["livez_failed"] == 0 and r["livez_max_ms"] < scaled(2000),
          "/livez failed %d of %d probes, worst %.0f ms" % (r["livez_failed"], r["livez_probes"],
                                                            r["livez_max_ms"]))
    # Held at the last look; on a starved TSan run many are between their 408 and their
    # reconnect then, so there: all 300 held at once at some point, none refused.
    if scaled(1) == 1:
        check(r["held_at_end"]["slow"] >= 280, "slow clients held: %s" % r["held_at_end"])
    else:
        check(r["slow_peak"] == 300 and r["slow_refused_connects"] == 0,
              "slow clients: peak %d, refused %d" % (r["slow_peak"], r["slow_refused_connects"]))
    check(r["sse_status"].get(200, 0) == 200, "streams admitted: %s" % r["sse_status"])
    check(r["sse_terminal"] == 200, "streams that saw the terminal event: %d" % r["sse_terminal"])
    check(all(s == "completed" for s in r["jobs"].values()), "jobs: %s" % r["jobs"])
    check(r["threads"]["peak"] < (100 if scaled(1) == 1 else 500),
          "threads with 500 connections: %s" % r["threads"])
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


def scrape(port):
    """/metrics over a connection of its own (Connection: close) as {"name{labels}": value}."""
    s = socket.create_connection(("127.0.0.1", port), timeout=scaled(10))
    s.sendall(b"GET /metrics HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nConnection: close\r\n\r\n" % port)
    got = read_answer(s, scaled(10))
    s.close()
    check(got and got.startswith(b"HTTP/1.1 200"), "/metrics: %r" % (got or b"")[:200])
    out = {}
    for line in got.split(b"\r\n\r\n", 1)[1].decode().splitlines():
        if line and not line.startswith("#"):
            k, v = line.rsplit(" ", 1)
            out[k] = float(v)
    time.sleep(scaled(0.3))  # the daemon's side of the close (it lingers until our FIN) is done
    return out


def read_one(s):
    """One whole answer (head and Content-Length body) from a kept-alive connection."""
    s.settimeout(scaled(5))
    got = b""
    while b"\r\n\r\n" not in got:
        c = s.recv(4096)
        check(c, "closed mid-answer: %r" % got)
        got += c
    head, body = got.split(b"\r\n\r\n", 1)
    n = int(parse_raw(got).header("content-length", "0"))
    while len(body) < n:
        c = s.recv(4096)
        check(c, "closed mid-body: %r" % got)
        body += c
    return head + b"\r\n\r\n" + body


def silent(ip, port):
    return socket.create_connection(("127.0.0.1", port), timeout=scaled(5), source_address=(ip, 0))


@test
def test_counters(make, source):
    """pbgid_http_connections_* and pbgid_http_event_streams_* on /metrics move by exactly what
    the test did: a per-client refusal (429), a max-connections refusal (503), 16 silent
    connections closed as idle, a head and a body cut by 408, one connection serving three
    requests (two reused) then closed idle, two event streams admitted and a third refused per
    client (429), and the gauges for what is open at the scrape."""
    # The silent connections must outlive the steps that need them open (slow under TSan).
    head_timeout = int(scaled(2))
    d = make(["--head-timeout", str(head_timeout), "--keep-alive", "1", "--max-connections", "16",
              "--max-connections-per-client", "4", "--max-streams-per-client", "2"]).start()
    host = b"Host: 127.0.0.1:%d\r\n" % d.port
    a = scrape(d.port)
    # Four silent connections from one address, a fifth refused at the per-client cap.
    held = [silent("127.0.0.7", d.port) for _ in range(4)]
    time.sleep(scaled(0.3))
    extra = silent("127.0.0.7", d.port)
    got = read_answer(extra, scaled(3))
    extra.close()
    check(got is not None and (got == b"" or got.startswith(b"HTTP/1.1 429")),
          "a fifth connection from 127.0.0.7: %r" % got)
    # Twelve more from three addresses fill --max-connections 16; the seventeenth gets 503.
    held += [silent("127.0.0.%d" % (8 + i // 4), d.port) for i in range(12)]
    time.sleep(scaled(0.3))
    extra = silent("127.0.0.11", d.port)
    got = read_answer(extra, scaled(3))
    extra.close()
    check(got is not None and (got == b"" or got.startswith(b"HTTP/1.1 503")),
          "a seventeenth connection: %r" % got)
    # All 16 sent nothing: closed quietly once --head-timeout passes.
    for h in held:
        got = read_answer(h, head_timeout + scaled(4))
        h.close()
        check(got == b"", "a silent connection got %r" % got)
    time.sleep(scaled(0.3))
    # A head that stops half-way and a body that stops after 10 of 1,000 bytes: 408 each.
    s = silent("127.0.0.12", d.port)
    s.sendall(b"GET /livez HTTP/1.1\r\n" + host + b"X-Slow: ")
    got = read_answer(s, head_timeout + scaled(4))
    s.close()
    check(got and got.startswith(b"HTTP/1.1 408"), "half a head: %r" % got)
    s = silent("127.0.0.12", d.port)
    s.sendall(b"POST /v1/jobs HTTP/1.1\r\n" + host + b"Content-Type: application/json\r\n"
              b"Content-Length: 1000\r\n\r\n{\"scene\": ")
    got = read_answer(s, head_timeout + scaled(4))
    s.close()
    check(got and got.startswith(b"HTTP/1.1 408"), "10 bytes of a body: %r" % got)
    # Three requests on one kept-alive connection, then idle past --keep-alive (1 s).
    s = silent("127.0.0.13", d.port)
    for _ in range(3):
        s.sendall(b"GET /livez HTTP/1.1\r\n" + host + b"\r\n")
        got = read_one(s)
        check(got.startswith(b"HTTP/1.1 200"), "a kept-alive /livez: %r" % got)
    got = read_answer(s, scaled(4))
    s.close()
    check(got == b"", "the kept-alive connection, idle: %r" % got)
    # Two event streams held from one address, a third refused at --max-streams-per-client 2.
    streams = []
    for _ in range(2):
        s = silent("127.0.0.14", d.port)
        s.sendall(b"GET /v1/events HTTP/1.1\r\n" + host + b"\r\n")
        s.settimeout(scaled(10))
        got = b""
        while b"event: ready" not in got:
            c = s.recv(4096)
            check(c, "an event stream closed: %r" % got)
            got += c
        check(got.startswith(b"HTTP/1.1 200"), "event stream: %r" % got[:200])
        streams.append(s)
    s = silent("127.0.0.14", d.port)
    s.sendall(b"GET /v1/events HTTP/1.1\r\n" + host + b"Connection: close\r\n\r\n")
    got = read_answer(s, scaled(10))
    s.close()
    check(got and got.startswith(b"HTTP/1.1 429") and b"too_many_streams" in got,
          "a third stream: %r" % (got or b"")[:300])
    time.sleep(scaled(0.3))
    b = scrape(d.port)

    def delta(name):
        return b.get(name, 0) - a.get(name, 0)
    # The scrape itself is one more connection and request (counted before its answer).
    want = {
        "pbgid_http_connections_accepted_total": 16 + 2 + 1 + 3 + 1,
        'pbgid_http_connections_refused_total{reason="per_client_cap"}': 1,
        'pbgid_http_connections_refused_total{reason="max_connections"}': 1,
        "pbgid_http_connections_idle_closed_total": 16 + 1,
        'pbgid_http_connections_timed_out_total{phase="head"}': 1,
        'pbgid_http_connections_timed_out_total{phase="body"}': 1,
        "pbgid_http_connections_requests_total": 1 + 3 + 3 + 1,
        "pbgid_http_connections_keep_alive_requests_total": 2,
        "pbgid_http_event_streams_admitted_total": 2,
        'pbgid_http_event_streams_refused_total{reason="per_client_cap"}': 1,
        'pbgid_http_event_streams_refused_total{reason="max_event_streams"}': 0,
    }
    moved = {k: delta(k) for k in want}
    log("moved: " + json.dumps(moved))
    for k, v in want.items():
        check(k in b and moved[k] == v, "%s moved by %s, not %d" % (k, moved.get(k), v))
    check(b["pbgid_http_connections_open"] == 3, "open at the scrape (itself and 2 streams): %s"
          % b["pbgid_http_connections_open"])
    check(b["pbgid_http_connections_open_peak"] == 16, "peak: %s"
          % b["pbgid_http_connections_open_peak"])
    check(b["pbgid_http_event_streams_open"] == 2, "streams open: %s"
          % b["pbgid_http_event_streams_open"])
    check(b["pbgid_http_handler_threads"] >= 4, "handler threads: %s"
          % b["pbgid_http_handler_threads"])
    for s in streams:
        s.close()
    time.sleep(scaled(1.0))
    c = scrape(d.port)
    check(c["pbgid_http_event_streams_open"] == 0 and c["pbgid_http_connections_open"] == 1,
          "after closing the streams: %d streams, %d connections open"
          % (c["pbgid_http_event_streams_open"], c["pbgid_http_connections_open"]))
    log("COUNTERS: every pbgid_http_connections_* and pbgid_http_event_streams_* counter moved "
        "by exactly what was done: %s" % json.dumps(moved))


if __name__ == "__main__":
    main(TESTS)
