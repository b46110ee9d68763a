#!/usr/bin/env python3
"""Issue 14's metrics and logs, against a real pbgid: the process_* figures against /proc of the
daemon's own process, pbgid_build_info against the source tree, the per-route request histogram
counting exactly the requests made (labelled by route pattern, never by raw path), render buckets
past 300 s, and JSON log lines carrying job, scene and route, with one access line per request.
Each test is one CTest test (`server.observability_NAME`); run one by hand with
  python3 tests/server/test_observability.py --pbgid build/server/pbgid --source . NAME"""
import json
import os
import re
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scenes  # noqa: E402
from harness import check, log, main  # noqa: E402
from test_pbgid import parse_prometheus  # noqa: E402

TINY = {"surfel_count": 500, "bounces": 0, "direct_samples": 1}
TESTS = {}
DURATION = "pbgid_http_request_duration_seconds"


def test(fn):
    TESTS[fn.__name__[5:]] = fn
    return fn


def scrape(d):
    r = d.get("/metrics")
    check(r.status == 200, "/metrics: %r" % r)
    return parse_prometheus(r.body.decode())


def value(samples, name, **labels):
    found = [v for lab, v in samples.get(name, []) if all(lab.get(k) == x for k, x in
                                                           labels.items())]
    check(len(found) == 1, "%s%s: %d samples" % (name, labels, len(found)))
    return found[0]


def proc_stat(pid):
    """utime + stime in seconds and the start time as Unix seconds, from /proc/PID/stat."""
    with open("/proc/%d/stat" % pid) as f:
        fields = f.read().rsplit(")", 1)[1].split()
    tick = os.sysconf("SC_CLK_TCK")
    with open("/proc/stat") as f:
        btime = next(int(l.split()[1]) for l in f if l.startswith("btime "))
    return (int(fields[11]) + int(fields[12])) / tick, btime + int(fields[19]) / tick


def proc_rss(pid):
    with open("/proc/%d/status" % pid) as f:
        return next(int(l.split()[1]) * 1024 for l in f if l.startswith("VmRSS:"))


@test
def test_process(make, source):
    """process_* equal what /proc says of the daemon's own process around the scrape."""
    t0 = time.time()
    d = make().start()
    t1 = time.time()
    pid = d.proc.pid
    sid = d.upload(scenes.box_glb()).json()["id"]
    d.wait_job(d.submit(sid, width=32, height=32, settings=TINY)["id"])
    cpu_before, start = proc_stat(pid)
    rss_before = proc_rss(pid)
    samples, types = scrape(d)
    cpu_after, _ = proc_stat(pid)
    rss_after = proc_rss(pid)
    fds = len(os.listdir("/proc/%d/fd" % pid))
    with open("/proc/%d/limits" % pid) as f:
        max_fds = next(int(l.split()[3]) for l in f if l.startswith("Max open files"))

    cpu = value(samples, "process_cpu_seconds_total")
    check(types["process_cpu_seconds_total"] == "counter", "cpu type")
    check(cpu_before <= cpu <= cpu_after and cpu > 0, "cpu %s not in [%s, %s]"
          % (cpu, cpu_before, cpu_after))
    rss = value(samples, "process_resident_memory_bytes")
    lo, hi = min(rss_before, rss_after), max(rss_before, rss_after)
    check(1 << 20 < rss < 4 << 30, "RSS %d B" % rss)
    check(0.9 * lo <= rss <= 1.1 * hi, "RSS %d not near /proc's %d..%d" % (rss, lo, hi))
    check(value(samples, "process_virtual_memory_bytes") >= rss, "virtual memory below RSS")
    st = value(samples, "process_start_time_seconds")
    check(abs(st - start) < 0.02, "start time %s, /proc says %s" % (st, start))
    check(t0 - 1 <= st <= t1 + 1, "start time %s outside the test's start %s..%s" % (st, t0, t1))
    open_fds = value(samples, "process_open_fds")
    # The scrape's own connection may or may not be closed by the time we list /proc.
    check(abs(open_fds - fds) <= 2 and open_fds >= 5, "open fds %s, /proc lists %d"
          % (open_fds, fds))
    check(value(samples, "process_max_fds") == max_fds, "max fds")
    for name in ("process_resident_memory_bytes", "process_open_fds", "process_max_fds",
                 "process_start_time_seconds", "process_virtual_memory_bytes"):
        check(types[name] == "gauge", name + " type")
    log("cpu %.2f s, RSS %.1f MB, %d fds of %d, started %.2f s before the test's clock"
        % (cpu, rss / 1e6, open_fds, max_fds, t1 - st))


@test
def test_build_info(make, source):
    d = make().start()
    samples, types = scrape(d)
    check(types["pbgid_build_info"] == "gauge", "build_info type")
    (labels, v), = samples["pbgid_build_info"]
    check(v == 1, "build_info value %s" % v)
    check(labels["version"] == d.get("/v1/version").json()["version"], "version %r" % labels)
    check(re.match(r"^(gcc|clang) \d", labels["compiler"]), "compiler %r" % labels["compiler"])
    check(labels["build_type"] in ("Release", "Debug", "RelWithDebInfo", "MinSizeRel"),
          "build type %r" % labels["build_type"])
    head = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=source,
                          capture_output=True, text=True)
    if head.returncode == 0:
        m = re.match(r"^([0-9a-f]{12})(-dirty)?$", labels["commit"])
        check(m, "commit %r is not 12 hex digits [-dirty]" % labels["commit"])
        # HEAD itself, or a commit before it when the tree moved on after the build.
        r = subprocess.run(["git", "merge-base", "--is-ancestor", m.group(1), "HEAD"],
                           cwd=source, capture_output=True)
        check(r.returncode == 0, "commit %s is not in the history of the source tree's HEAD %s"
              % (m.group(1), head.stdout.strip()))
    else:  # a source tarball: the build said so
        check(labels["commit"] == "unknown", "commit %r outside git" % labels["commit"])
    log("build info:", labels)


@test
def test_request_histogram(make, source):
    """The per-route histogram counts exactly the requests made, under the route's pattern."""
    d = make().start()
    sid = d.upload(scenes.box_glb()).json()["id"]
    job = d.submit(sid, width=16, height=16, settings=TINY)["id"]
    d.wait_job(job)
    before, types = scrape(d)
    check(types[DURATION] == "histogram", "duration type")
    base = {}
    for route, method in (("/v1/jobs/{id}", "GET"), ("/livez", "GET"), ("/v1/scenes/{id}", "GET"),
                          ("/v1/jobs/{id}/cancel", "POST"), ("", "GET")):
        found = [v for lab, v in before.get(DURATION + "_count", [])
                 if lab["route"] == route and lab["method"] == method]
        base[(route, method)] = found[0] if found else 0
    # 5 job views (3 of them 404s: an unknown id is the same route), 2 probes, 1 scene, 1 cancel
    # of a finished job (409), 2 paths no route serves.
    for i in range(2):
        check(d.get("/v1/jobs/" + job).status == 200, "job view")
    for i in range(3):
        check(d.get("/v1/jobs/%032x" % i).status == 404, "unknown job")
    for i in range(2):
        check(d.get("/livez").status == 200, "livez")
    check(d.get("/v1/scenes/" + sid).status == 200, "scene")
    check(d.curl("/v1/jobs/%s/cancel" % job, method="POST").status == 409, "cancel done job")
    check(d.get("/nope").status == 404 and d.get("/v1/nope/" + job).status == 404, "no route")
    after, _ = scrape(d)
    want = {("/v1/jobs/{id}", "GET"): 5, ("/livez", "GET"): 2, ("/v1/scenes/{id}", "GET"): 1,
            ("/v1/jobs/{id}/cancel", "POST"): 1, ("", "GET"): 2}
    for key, n in want.items():
        got = value(after, DURATION + "_count", route=key[0], method=key[1]) - base[key]
        check(got == n, "%s %s: %d requests counted, %d made" % (key[1], key[0], got, n))
    check(value(after, DURATION + "_count", route="/metrics", method="GET") >= 1,
          "the first scrape is counted")
    # Cumulative buckets ending in +Inf = count; no raw id ever becomes a label.
    routes = set()
    for lab, v in after[DURATION + "_count"]:
        routes.add(lab["route"])
        buckets = [(b["le"], bv) for b, bv in after[DURATION + "_bucket"]
                   if b["route"] == lab["route"] and b["method"] == lab["method"]]
        values = [bv for _, bv in buckets]
        check(values == sorted(values) and buckets[-1] == ("+Inf", v), "buckets of %s" % lab)
        check(len(buckets) == 18, "%d buckets" % len(buckets))
    check(not any(re.search(r"[0-9a-f]{32}", r) for r in routes), "raw ids in labels: %s" % routes)
    check(all(r == "" or r.startswith("/") for r in routes), "labels %s" % routes)
    render_les = [lab["le"] for lab, _ in after["pbgid_render_seconds_bucket"]]
    for le in ("300", "600", "1800", "3600", "7200", "14400", "+Inf"):
        check(le in render_les, "render bucket le=%s missing: %s" % (le, render_les))
    log("%d route series; render buckets %s" % (len(after[DURATION + "_count"]), render_les))


@test
def test_json_logs(make, source):
    """--log-format json: every line is one JSON object; lines during a job carry job and scene,
    lines during a request its route, and each request ends with one access line."""
    d = make(["--log-format", "json"]).start()
    sid = d.upload(scenes.box_glb()).json()["id"]
    job = d.submit(sid, width=16, height=16, settings=TINY)["id"]
    d.wait_job(job)
    view = d.get("/v1/jobs/" + job)
    check(view.status == 200, "job view")
    missing = d.get("/v1/jobs/" + "0" * 32)
    d.stop()
    with open(d.log_path) as f:
        lines = [json.loads(line) for line in f if line.strip()]  # fails on a non-JSON line
    for line in lines:
        check({"time", "level", "msg"} <= set(line), "line without time/level/msg: %s" % line)

    running = [l for l in lines if l["msg"].startswith("job %s running" % job)]
    check(len(running) == 1, "running lines: %s" % running)
    check(running[0].get("job") == job and running[0].get("scene") == sid,
          "the running line lacks job/scene fields: %s" % running[0])
    done = [l for l in lines if l["msg"].startswith("job %s completed" % job)]
    check(len(done) == 1 and done[0].get("job") == job and done[0].get("scene") == sid,
          "completion line: %s" % done)
    stored = [l for l in lines if l["msg"].startswith("scene %s stored" % sid)]
    check(len(stored) == 1 and stored[0].get("route") == "/v1/scenes",
          "the upload's line lacks route: %s" % stored)

    access = [l for l in lines if "status" in l and "duration_ms" in l]
    views = [l for l in access if l.get("path") == "/v1/jobs/" + job and l["method"] == "GET"]
    check(views, "no access line for GET /v1/jobs/%s" % job)
    a = views[-1]
    check(a["route"] == "/v1/jobs/{id}" and a["status"] == 200, "access line %s" % a)
    check(a["bytes"] == len(view.body), "access bytes %s, body %d" % (a["bytes"], len(view.body)))
    check(0 < a["duration_ms"] < 60000 and a["remote"] == "127.0.0.1", "access line %s" % a)
    check(a["msg"].startswith("GET /v1/jobs/%s -> 200" % job), "access msg %r" % a["msg"])
    m = [l for l in access if l.get("path") == "/v1/jobs/" + "0" * 32]
    check(len(m) == 1 and m[0]["status"] == 404 and m[0]["bytes"] == len(missing.body),
          "404 access line: %s" % m)
    posts = [l for l in access if l["method"] == "POST"]
    check(sorted(l["route"] for l in posts) == ["/v1/jobs", "/v1/scenes"],
          "one access line per POST: %s" % [(l["route"], l["status"]) for l in posts])
    log("%d log lines, %d access lines; %s" % (len(lines), len(access), json.dumps(a)))


if __name__ == "__main__":
    main(TESTS)
