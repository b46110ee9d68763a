#!/usr/bin/env python3
"""Opens many /events streams against a real pbgid and times /livez meanwhile (issue 18 item 1).
  python3 tests/server/bench_streams.py --pbgid build/server/pbgid [--streams 500] [--sources 1]
Streams are spread over --sources client addresses (127.0.0.1, 127.0.0.2, ...). Prints how many
streams were admitted and refused, and /livez's median, p99 and worst over the probes (a probe
that gets no answer within 5 s counts as 5000 ms)."""
import argparse
import os
import socket
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scenes  # noqa: E402
from harness import Daemon  # noqa: E402


def livez_ms(port):
    t0 = time.time()
    try:
        s = socket.create_connection(("127.0.0.1", port), timeout=5)
        s.settimeout(5)
        s.sendall(b"GET /livez HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nConnection: close\r\n\r\n" % port)
        ok = s.recv(64).startswith(b"HTTP/1.1 200")
        s.close()
        return (time.time() - t0) * 1000 if ok else 5000.0
    except OSError:
        return 5000.0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pbgid", required=True)
    ap.add_argument("--streams", type=int, default=500)
    ap.add_argument("--sources", type=int, default=1)
    ap.add_argument("--probes", type=int, default=40)
    a = ap.parse_args()
    d = Daemon(a.pbgid, tempfile.mkdtemp(prefix="pbgid-bench-streams-"), ["--workers", "1"])
    d.start()
    try:
        sid = d.upload(scenes.box_glb()).json()["id"]
        d.submit(sid, width=256, height=256, settings={"surfel_count": 3000})
        job = d.submit(sid, width=8, height=8, settings={"bounces": 0})["id"]
        socks, admitted, refused = [], 0, 0
        for i in range(a.streams):
            src = "127.0.0.%d" % (1 + i % a.sources)
            try:
                s = socket.create_connection(("127.0.0.1", d.port), timeout=2,
                                             source_address=(src, 0))
                s.sendall(b"GET /v1/jobs/%s/events HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n\r\n" %
                          (job.encode(), d.port))
                socks.append(s)
            except OSError:
                refused += 1
        time.sleep(2)
        for s in socks:
            try:
                s.settimeout(0.05)
                head = s.recv(256)
                admitted += head.startswith(b"HTTP/1.1 200")
                refused += head.startswith(b"HTTP/1.1 429")
            except OSError:
                pass
        lat = sorted(livez_ms(d.port) for _ in range(a.probes))
        print("streams %d from %d addresses: %d admitted, %d refused (429 or connect), "
              "no answer yet %d" % (a.streams, a.sources, admitted, refused,
                                    a.streams - admitted - refused))
        print("/livez over %d probes: median %.1f ms, p99 %.1f ms, worst %.1f ms" %
              (len(lat), lat[len(lat) // 2], lat[int(len(lat) * 0.99) - 1], lat[-1]))
        for s in socks:
            s.close()
    finally:
        d.stop()


if __name__ == "__main__":
    main()
