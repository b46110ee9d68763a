#!/usr/bin/env python3
"""Slow clients and event streams against a real pbgid, /livez timed meanwhile (issue 18 item 1).

  python3 tests/server/bench_connections.py --pbgid build/server/pbgid \
      [--slow 2000] [--streams 1000] [--duration 30] [-- daemon flags...]

Opens --slow clients that send a request head one byte every --byte-every seconds (reconnecting
when the daemon closes them, as an attacker would) and --streams event streams on
/v1/jobs/{id}/events of a job queued behind a blocker, every --stream-events-share-th one on
/v1/events. Slow clients come from 127.0.1.x, streams from 127.0.2.x (--sources addresses each),
the probes from 127.0.0.1. While they are open: /livez every 100 ms on a fresh connection (no
answer in 5 s counts as 5000 ms), a job submitted and waited for, and the daemon's threads, RSS
and open files sampled. Prints one summary; exits 1 when a stated goal is missed (--goal-p99-ms,
accepted jobs complete, streams see their job's terminal event). Standard library only."""
import argparse
import asyncio
import json
import os
import multiprocessing
import resource
import socket
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scenes  # noqa: E402
from harness import Daemon  # noqa: E402


class Stats:
    def __init__(self):
        self.slow_open = 0          # slow connections open now
        self.slow_peak = 0
        self.slow_connects = 0
        self.slow_refused = 0       # connect() failed
        self.slow_closed = 0        # the daemon closed a slow client
        self.slow_lifetimes = []    # seconds from connect to the daemon's close
        self.slow_answers = {}      # status -> count of answers the daemon sent a slow client
        self.sse_open = 0
        self.sse_peak = 0
        self.sse_status = {}        # status -> count
        self.sse_terminal = 0       # streams that saw their job's terminal event
        self.sse_ended = 0          # streams the daemon ended without a terminal event
        self.samples = []           # (threads, rss_kib, fds)


def note(msg):
    print("[%s] %s" % (time.strftime("%H:%M:%S"), msg), file=sys.stderr, flush=True)


def src(base, i, n):
    return "127.0.%d.%d" % (base, 1 + i % n)


async def http(port, method, path, body=b"", ctype="application/json", timeout=10.0):
    """One request on a fresh connection; returns (status, body) or (0, b"") on failure."""
    try:
        r, w = await asyncio.wait_for(asyncio.open_connection("127.0.0.1", port), timeout)
        head = "%s %s HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nConnection: close\r\n" % (method, path, port)
        if body or method in ("POST", "PATCH"):
            head += "Content-Type: %s\r\nContent-Length: %d\r\n" % (ctype, len(body))
        w.write(head.encode() + b"\r\n" + body)
        data = await asyncio.wait_for(r.read(), timeout)
        w.close()
        status = int(data.split(b" ", 2)[1]) if data.startswith(b"HTTP/1.1 ") else 0
        return status, data.partition(b"\r\n\r\n")[2]
    except (OSError, asyncio.TimeoutError, ValueError, IndexError):
        return 0, b""


def probe_livez(port, stop, results, timeout=5.0):
    """In its own process, so the load generator's event loop does not delay the probes: /livez
    every 100 ms on a fresh connection; puts [(time, ms)] on `results` once `stop` is set. An
    answer not in within `timeout` s counts as that long, and failed."""
    out = []
    while not stop.is_set():
        t0 = time.monotonic()
        ms = timeout * 1000
        try:
            s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
            s.settimeout(timeout)
            s.sendall(b"GET /livez HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nConnection: close\r\n\r\n"
                      % port)
            got = b""
            while True:
                c = s.recv(4096)
                if not c:
                    break
                got += c
            s.close()
            if got.startswith(b"HTTP/1.1 200") and b"alive" in got:
                ms = (time.monotonic() - t0) * 1000
        except OSError:
            pass
        out.append((t0, ms))
        stop.wait(max(0.0, 0.1 - (time.monotonic() - t0)))
    results.put(out)


async def slow_client(port, source, every, st, stop):
    head = ("GET /v1/version HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nX-Slow: " % port).encode()
    while not stop.is_set():
        try:
            r, w = await asyncio.wait_for(
                asyncio.open_connection("127.0.0.1", port, local_addr=(source, 0)), 10)
        except (OSError, asyncio.TimeoutError):
            st.slow_refused += 1
            await asyncio.sleep(1.0)
            continue
        st.slow_connects += 1
        st.slow_open += 1
        st.slow_peak = max(st.slow_peak, st.slow_open)
        t0, i, got = time.monotonic(), 0, b""
        try:
            while not stop.is_set():
                w.write(head[i:i + 1] if i < len(head) else b"a")
                i += 1
                await w.drain()
                try:
                    data = await asyncio.wait_for(r.read(4096), every)
                except asyncio.TimeoutError:
                    continue
                got += data
                if not data:  # the daemon closed us
                    st.slow_closed += 1
                    st.slow_lifetimes.append(time.monotonic() - t0)
                    if got.startswith(b"HTTP/1.1 "):
                        code = int(got.split(b" ", 2)[1])
                        st.slow_answers[code] = st.slow_answers.get(code, 0) + 1
                    break
        except OSError:
            st.slow_closed += 1
            st.slow_lifetimes.append(time.monotonic() - t0)
        finally:
            st.slow_open -= 1
            w.close()
        await asyncio.sleep(0.5)


async def stream(port, source, path, job, st, stop):
    try:
        r, w = await asyncio.wait_for(
            asyncio.open_connection("127.0.0.1", port, local_addr=(source, 0)), 10)
        w.write(("GET %s HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n\r\n" % (path, port)).encode())
        head = await asyncio.wait_for(r.readuntil(b"\r\n\r\n"), 30)
    except (OSError, asyncio.TimeoutError, asyncio.IncompleteReadError, asyncio.LimitOverrunError):
        st.sse_status[0] = st.sse_status.get(0, 0) + 1
        return
    code = int(head.split(b" ", 2)[1])
    st.sse_status[code] = st.sse_status.get(code, 0) + 1
    if code != 200:
        w.close()
        return
    st.sse_open += 1
    st.sse_peak = max(st.sse_peak, st.sse_open)
    seen, terminal = b"", False
    # A job's stream ends with `event: completed`; the job list's carries the job's new state.
    mark = (b"event: completed" if path != "/v1/events"
            else b'"id":"%s"' % job.encode())
    try:
        while True:
            data = await r.read(65536)
            if not data:
                break
            seen = (seen + data)[-8192:]
            for event in seen.split(b"\n\n")[:-1]:
                if mark in event and (path != "/v1/events" or b'"state":"completed"' in event):
                    terminal = True
            seen = seen[seen.rfind(b"\n\n") + 2:] if b"\n\n" in seen else seen
            if terminal and path == "/v1/events":
                break  # the job list never ends
    except OSError:
        pass
    finally:
        st.sse_open -= 1
        st.sse_terminal += terminal
        st.sse_ended += not terminal
        w.close()


def cpu_s(pid):
    """User + system CPU seconds of a process so far."""
    try:
        f = open("/proc/%d/stat" % pid).read().rsplit(")", 1)[1].split()
        return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return 0.0


def sample(pid):
    try:
        status = open("/proc/%d/status" % pid).read()
        val = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
        return (int(val["Threads"]), int(val["VmRSS"].split()[0]),
                len(os.listdir("/proc/%d/fd" % pid)))
    except (OSError, KeyError, ValueError):
        return 0, 0, 0


async def sampler(pid, st, stop):
    while not stop.is_set():
        st.samples.append(sample(pid))
        await asyncio.sleep(1.0)


async def wait_job(port, job, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        s, body = await http(port, "GET", "/v1/jobs/" + job, timeout=5.0)
        if s == 200:
            state = json.loads(body)["state"]
            if state in ("completed", "failed", "canceled"):
                return state
        await asyncio.sleep(0.5)
    return "timeout"


def pct(xs, p):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(p / 100.0 * len(xs)))] if xs else float("nan")


async def run(a, d):
    probe_timeout = getattr(a, "probe_timeout", 5.0)
    port, pid = d.port, d.proc.pid
    sid = json.loads((await http(port, "POST", "/v1/scenes", scenes.box_glb(),
                                 "model/gltf-binary"))[1])["id"]

    async def submit(fields):
        s, body = await http(port, "POST", "/v1/jobs", json.dumps(dict(scene=sid, **fields)).encode(),
                             timeout=30.0)
        if s != 202:
            note("submit answered %d: %r" % (s, body[:200]))
            return None
        return json.loads(body)["id"]

    # The streamed job waits behind a blocker, so its streams stay open through the hold.
    blocker = await submit(dict(width=a.blocker_size, height=a.blocker_size,
                                settings={"surfel_count": 3000}))
    watched = await submit(dict(width=8, height=8, settings={"bounces": 0}))
    st, stop, stop_slow = Stats(), asyncio.Event(), asyncio.Event()
    probe_stop, probe_out = multiprocessing.Event(), multiprocessing.Queue()
    prober = multiprocessing.Process(target=probe_livez, args=(port, probe_stop, probe_out, probe_timeout),
                                     daemon=True)
    prober.start()
    tasks = [asyncio.create_task(sampler(pid, st, stop))]
    base = sample(pid)
    t0 = time.monotonic()
    for i in range(max(a.slow, a.streams)):  # ramp: both kinds interleaved, ~1,000 per second
        if i < a.slow:
            tasks.append(asyncio.create_task(
                slow_client(port, src(1, i, a.sources), a.byte_every, st, stop_slow)))
        if i < a.streams:
            path = ("/v1/events" if a.events_share and i % a.events_share == 0
                    else "/v1/jobs/%s/events" % watched)
            tasks.append(asyncio.create_task(stream(port, src(2, i, a.sources), path, watched, st,
                                                    stop)))
        if i % 100 == 99:
            await asyncio.sleep(0.1)
    ramp_s = time.monotonic() - t0
    hold_t0 = time.monotonic()
    cpu0, own0 = cpu_s(pid), cpu_s(os.getpid())
    note("ramp done in %.1f s: %d slow open, %d streams open %s" % (ramp_s, st.slow_open,
                                                                  st.sse_open, st.sse_status))
    await asyncio.sleep(2.0)
    during = await submit(dict(width=8, height=8, settings={"bounces": 0}))
    await asyncio.sleep(a.duration)
    held = dict(slow=st.slow_open, sse=st.sse_open)
    hold_t1 = time.monotonic()
    hold_cpu = dict(daemon=round(cpu_s(pid) - cpu0, 1), load_tool=round(cpu_s(os.getpid()) - own0, 1),
                    wall=round(hold_t1 - hold_t0, 1))
    note("hold done: %s, threads/RSS/fds %s" % (held, st.samples[-1] if st.samples else None))
    hold_samples = list(st.samples)
    # Then the jobs must finish while the slow clients are still there.
    states, t_jobs = {}, time.monotonic()
    for name, job in (("blocker", blocker), ("watched", watched), ("during", during)):
        left = a.job_timeout - (time.monotonic() - t_jobs)
        if job is None:
            states[name] = "submit refused"
            continue
        states[name] = await wait_job(port, job, left) if left > 0 else "timeout"
        note("job %s: %s after %.0f s" % (name, states[name], time.monotonic() - t_jobs))
    await asyncio.sleep(2.0)  # the streams' terminal events
    probe_stop.set()
    probes = probe_out.get()
    prober.join()
    stop_slow.set()
    stop.set()
    await asyncio.sleep(1.0)
    for t in tasks:
        t.cancel()
    await asyncio.gather(*tasks, return_exceptions=True)
    await asyncio.sleep(3.0)
    after = sample(pid)

    lat = [ms for _, ms in probes]
    hold_livez = [ms for t, ms in probes if hold_t0 <= t <= hold_t1]
    thr = [s[0] for s in hold_samples] or [0]
    rss = [s[1] for s in hold_samples] or [0]
    fds = [s[2] for s in hold_samples] or [0]
    out = {
        "slow": a.slow, "streams": a.streams, "sources": a.sources, "ramp_s": round(ramp_s, 1),
        "held_at_end": held, "slow_peak": st.slow_peak, "slow_connects": st.slow_connects,
        "slow_refused_connects": st.slow_refused, "slow_closed_by_daemon": st.slow_closed,
        "slow_lifetime_p50_s": round(pct(st.slow_lifetimes, 50), 1),
        "slow_lifetime_max_s": round(max(st.slow_lifetimes or [0]), 1),
        "slow_answers": st.slow_answers, "sse_peak": st.sse_peak, "sse_status": st.sse_status,
        "sse_terminal": st.sse_terminal, "sse_ended_early": st.sse_ended,
        "livez_probes": len(lat), "livez_failed": sum(1 for x in lat if x >= probe_timeout * 1000),
        "livez_p50_ms": round(pct(lat, 50), 1), "livez_p99_ms": round(pct(lat, 99), 1),
        "livez_max_ms": round(max(lat or [0]), 1),
        "hold_livez_p50_ms": round(pct(hold_livez, 50), 1),
        "hold_livez_p99_ms": round(pct(hold_livez, 99), 1),
        "hold_cpu_s": hold_cpu, "loadavg": open("/proc/loadavg").read().split()[:3],
        "jobs": states, "threads": {"before": base[0], "peak": max(thr), "after": after[0]},
        "rss_mib": {"before": round(base[1] / 1024, 1), "peak": round(max(rss) / 1024, 1),
                    "after": round(after[1] / 1024, 1)},
        "fds": {"before": base[2], "peak": max(fds), "after": after[2]},
    }
    ok = (out["livez_p99_ms"] < a.goal_p99_ms and all(s == "completed" for s in states.values())
          and (st.sse_status.get(200, 0) == 0 or st.sse_terminal == st.sse_status.get(200, 0)))
    out["goal"] = ("%s: /livez p99 %.1f ms (goal < %g), jobs %s, streams %d/%d saw the terminal "
                   "event" % ("met" if ok else "MISSED", out["livez_p99_ms"], a.goal_p99_ms,
                              states, st.sse_terminal, st.sse_status.get(200, 0)))
    out["ok"] = ok
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pbgid", required=True)
    ap.add_argument("--slow", type=int, default=2000)
    ap.add_argument("--streams", type=int, default=1000)
    ap.add_argument("--sources", type=int, default=64,
                    help="client addresses per kind (1,000 streams / 64 <= 16 per client)")
    ap.add_argument("--byte-every", type=float, default=2.0)
    ap.add_argument("--duration", type=float, default=30.0, help="seconds held after the ramp")
    ap.add_argument("--events-share", type=int, default=10,
                    help="every Nth stream on /v1/events (0: none)")
    ap.add_argument("--blocker-size", type=int, default=128)
    ap.add_argument("--job-timeout", type=float, default=180.0,
                    help="seconds for the three jobs together, after the hold")
    ap.add_argument("--goal-p99-ms", type=float, default=50.0)
    ap.add_argument("daemon_args", nargs="*", help="flags for pbgid (after --)")
    a = ap.parse_args()
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))
    d = Daemon(a.pbgid, tempfile.mkdtemp(prefix="pbgid-bench-conn-"),
               ["--workers", "1"] + a.daemon_args)
    d.start()
    try:
        out = asyncio.run(run(a, d))
    finally:
        d.stop()
    print(json.dumps(out, indent=1))
    return 0 if out["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
