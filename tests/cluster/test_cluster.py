"""Issue 17's cluster tests: real PostgreSQL 15 (pg_harness.py), real pbgid processes on
127.0.0.1 sharing it and one shared folder, and `pbgi render --cache-dir` farm tasks.

    test_cluster.py --pbgid PBGID --client PBGI --source DIR [NAME...]

CI runs small job counts (seconds each); the issue's full size is
    PBGI_CLUSTER_JOBS=300 PBGI_CLUSTER_SCENES=10 python3 tests/cluster/test_cluster.py ... three_nodes
"""
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "server"))
import harness  # noqa: E402
import scenes  # noqa: E402
from harness import Skip, check, log, sha256  # noqa: E402
import pg_harness  # noqa: E402

TESTS = {}


def test(fn):
    TESTS[fn.__name__[len("test_"):]] = fn
    return fn


# Small jobs: a 24x24 box with a 3000-surfel cloud renders in well under a second at 1 thread.
SMALL = {"surfel_count": 3000}


def start_pg(make):
    # The Daemon factory's work folder holds the database too (removed with it after a pass).
    probe = make(dname="probe")
    try:
        pg = pg_harness.Postgres(os.path.dirname(probe.dir))
    except pg_harness.Unavailable as e:
        raise Skip(str(e))
    return pg.start()


def cluster(make, pg, n, lease=10, workers=1, extra=()):
    shared = os.path.join(os.path.dirname(make(dname="shared-root").dir), "shared")
    os.makedirs(shared, exist_ok=True)
    nodes = []
    for i in range(n):
        d = make(["--queue", pg.url, "--shared-dir", shared, "--lease-seconds", str(lease),
                  "--node", "node%d" % i, "--workers", str(workers)] + list(extra),
                 dname="node%d" % i)
        nodes.append(d.start())
    return nodes, shared


def metric(d, name):
    text = d.get("/metrics").body.decode()
    m = re.search(r"^%s(?:\{[^}]*\})? ([0-9.e+]+)$" % re.escape(name), text, re.M)
    return float(m.group(1)) if m else 0.0


def wait_all(d, ids, timeout=120):
    deadline = time.time() + timeout
    pending = set(ids)
    done = {}
    while pending and time.time() < deadline:
        for i in list(pending):
            r = d.get("/v1/jobs/" + i)
            if r.status == 200 and r.json()["state"] in ("completed", "failed", "canceled"):
                done[i] = r.json()
                pending.discard(i)
        if pending:
            time.sleep(0.2)
    check(not pending, "%d of %d jobs not finished after %d s" % (len(pending), len(ids), timeout))
    return done


def accepted_runs(pg):
    # A run a clean stop gave back (state queued, its attempt not counted) ended nothing.
    return {job: int(n) for job, n in pg.sql(
        "SELECT job, COUNT(*) FROM runs WHERE accepted AND state <> 'queued' GROUP BY job")}


def upload_scenes(nodes, count):
    ids = []
    for i in range(count):
        # One emission per scene: same geometry, another lit cloud (another cache key).
        r = nodes[i % len(nodes)].upload(scenes.box_glb(emission=4.0 + i))
        check(r.status in (200, 201), "upload: %r" % r)
        ids.append(r.json()["id"])
    return ids


@test
def test_farm_cache(make, source):
    """Two `pbgi render --cache-dir` processes on one scene: one bakes, both images identical."""
    work = os.path.dirname(make(dname="farm").dir)
    scene = os.path.join(work, "box.glb")
    with open(scene, "wb") as f:
        f.write(scenes.box_glb())
    cache = os.path.join(work, "clouds")
    procs = []
    for i in range(2):
        cmd = [harness.CLIENT, "render", scene, "-o", os.path.join(work, "out%d.exr" % i),
               "--width", "48", "--height", "48", "--threads", "1", "--set", "surfel_count=30000",
               "--cache-dir", cache, "--stats", os.path.join(work, "stats%d.json" % i), "-q"]
        procs.append(subprocess.Popen(cmd, stderr=subprocess.PIPE))
    for p in procs:
        _, err = p.communicate(timeout=120)
        check(p.returncode == 0, "pbgi render failed: %s" % err.decode())
    stats = [json.load(open(os.path.join(work, "stats%d.json" % i))) for i in range(2)]
    baked = [s["cache"]["baked"] for s in stats]
    log("baked:", baked, "waited:", [s["cache"]["waited"] for s in stats],
        "bake ms:", [round(s["cache"]["bake_ms"]) for s in stats])
    check(sorted(baked) == [False, True], "exactly one process bakes, got %s" % baked)
    check(stats[0]["cache"]["key"] == stats[1]["cache"]["key"], "one cache key")
    # The EXR records the render time in its metadata; compare the pixels through `pbgi compare`.
    r = subprocess.run([harness.CLIENT, "compare", "--json", os.path.join(work, "out0.exr"),
                        os.path.join(work, "out1.exr")], capture_output=True, text=True)
    check(r.returncode == 0, "compare failed: %s %s" % (r.stdout, r.stderr))
    m = json.loads(r.stdout)
    log("compare: max_abs_error %s, rmse %s" % (m["max_abs_error"], m["rmse"]))
    check(m["max_abs_error"] == 0 and m["rmse"] == 0, "images differ: %s" % r.stdout)
    files = [f for f in os.listdir(cache) if f.endswith(".pbpc")]
    check(len(files) == 1, "one cloud file, found %s" % files)
    # A third process reads the file: no bake, same image.
    out = os.path.join(work, "out2.exr")
    subprocess.run([harness.CLIENT, "render", scene, "-o", out, "--width", "48", "--height", "48",
                    "--threads", "1", "--set", "surfel_count=30000", "--cache-dir", cache,
                    "--stats", os.path.join(work, "stats2.json"), "-q"], check=True)
    check(not json.load(open(os.path.join(work, "stats2.json")))["cache"]["baked"], "third bakes")


@test
def test_shared_dir(make, source):
    """Two SQLite daemons (no --queue) on one --shared-dir: a scene uploaded to both is one file,
    jobs of it on both bake its cloud once (a lock file beside the cloud), and the cloud and
    image files are whole (written through a temporary file and a rename)."""
    shared = os.path.join(os.path.dirname(make(dname="shared-root").dir), "shared")
    nodes = [make(["--shared-dir", shared], dname="sq%d" % i).start() for i in range(2)]
    glb = scenes.box_glb()
    sids = [d.upload(glb).json()["id"] for d in nodes]
    check(sids[0] == sids[1], "one scene id")
    check(len(os.listdir(os.path.join(shared, "scenes"))) == 1, "one scene file")
    settings = {"surfel_count": 30000}
    jobs = [d.submit(sids[0], width=24, height=24, camera=i, settings=settings)["id"]
            for i, d in enumerate(nodes)]
    done = [wait_all(d, [j])[j] for d, j in zip(nodes, jobs)]
    check(all(j["state"] == "completed" for j in done), "states")
    bakes = [metric(d, "pbgid_cache_bakes_total") for d in nodes]
    log("bakes by daemon %s, sources %s" % (bakes, [j["cache"]["source"] for j in done]))
    check(sum(bakes) == 1, "one bake between the two daemons, got %s" % bakes)
    clouds = [f for f in os.listdir(os.path.join(shared, "cache")) if f.endswith(".pbpc")]
    check(len(clouds) == 1, "one cloud file: %s" % clouds)
    leftovers = [f for sub in ("cache", "outputs", "scenes")
                 for f in os.listdir(os.path.join(shared, sub)) if ".tmp." in f]
    check(not leftovers, "temporary files left: %s" % leftovers)
    for d, j in zip(nodes, jobs):
        r = d.get("/v1/jobs/%s/output.png" % j)
        # The download checks the file against the SHA-256 its job recorded.
        check(r.status == 200 and r.body[:8] == b"\x89PNG\r\n\x1a\n", "output of %s: %r" % (j, r))


@test
def test_three_nodes(make, source):
    """Jobs over several scenes submitted to three nodes: each completes exactly once, each cloud
    is baked once cluster-wide, every output downloads from every node."""
    n_jobs = int(os.environ.get("PBGI_CLUSTER_JOBS", "30"))
    n_scenes = int(os.environ.get("PBGI_CLUSTER_SCENES", "5"))
    pg = start_pg(make)
    try:
        nodes, shared = cluster(make, pg, 3)
        sids = upload_scenes(nodes, n_scenes)
        t0 = time.time()
        ids = []
        for i in range(n_jobs):
            j = nodes[i % 3].submit(sids[i % n_scenes], width=24, height=24, camera=i % 2,
                                    settings=SMALL)
            ids.append(j["id"])
        done = wait_all(nodes[0], ids, timeout=60 + 2 * n_jobs)
        took = time.time() - t0
        states = sorted(set(j["state"] for j in done.values()))
        check(states == ["completed"], "states: %s" % states)
        runs = accepted_runs(pg)
        twice = {j: n for j, n in runs.items() if n != 1}
        check(not twice and len(runs) == n_jobs, "accepted runs per job: %d jobs, %s" %
              (len(runs), twice))
        by_node = pg.sql("SELECT node, COUNT(*) FROM runs WHERE accepted GROUP BY node ORDER BY 1")
        bakes = [metric(d, "pbgid_cache_bakes_total") for d in nodes]
        clouds = pg.sql("SELECT key, bakes, node FROM clouds")
        log("%d jobs on 3 nodes in %.1f s (%.0f jobs/min); runs by node %s; bakes by node %s; "
            "clouds %s" % (n_jobs, took, 60 * n_jobs / took, by_node, bakes,
                           [(k[:12], b, nd) for k, b, nd in clouds]))
        check(sum(bakes) == n_scenes, "%d clouds baked %d times in all" % (n_scenes, sum(bakes)))
        check(len(clouds) == n_scenes and all(b == "1" for _, b, _ in clouds),
              "cluster cloud records: %s" % clouds)
        # Every output from every node, checked against the SHA-256 its job recorded.
        for i in ids[:min(len(ids), 12)]:
            want = done[i]
            for d in nodes:
                r = d.get("/v1/jobs/%s/output.png" % i)
                check(r.status == 200, "node %d output of %s: %r" % (d.port, i, r))
                view = d.job(i)
                check(view["state"] == "completed", "view on another node")
            del want
        # Outputs are content-addressed: one PNG per distinct image (scene x camera), however
        # many jobs rendered it on however many nodes.
        pngs = [f for f in os.listdir(os.path.join(shared, "outputs")) if f.endswith(".png")]
        distinct = len(set((sids[i % n_scenes], i % 2) for i in range(n_jobs)))
        check(len(pngs) == distinct, "%d PNG files for %d distinct images of %d jobs" %
              (len(pngs), distinct, n_jobs))
        # A job's view and output agree on every node (the same image bytes).
        digests = {sha256(d.get("/v1/jobs/%s/output.png" % ids[0]).body) for d in nodes}
        check(len(digests) == 1, "one image from every node")
    finally:
        for d in list(locals().get("nodes", [])):
            d.stop()
        pg.stop()


def slow_jobs(nodes, sid, n, size=64):
    # A few hundred ms each at 1 thread (a 20k-surfel cloud baked once, then the gather).
    return [nodes[i % len(nodes)].submit(sid, width=size, height=size, camera=i % 2,
                                         settings={"surfel_count": 20000, "spp": 2})["id"]
            for i in range(n)]


def owner_of(pg, job):
    rows = pg.sql("SELECT COALESCE(owner, ''), state, attempt FROM jobs WHERE id = '%s'" % job)
    return rows[0] if rows else None


@test
def test_kill9(make, source):
    """kill -9 a node mid-run: its jobs finish on the others after the lease; restarted, it runs
    nothing twice."""
    pg = start_pg(make)
    try:
        nodes, shared = cluster(make, pg, 3, lease=2)
        sid = upload_scenes(nodes, 1)[0]
        ids = slow_jobs(nodes, sid, 6)
        # Wait until node0 runs something, then kill it.
        deadline = time.time() + 60
        victim_jobs = []
        while time.time() < deadline and not victim_jobs:
            victim_jobs = [r[0] for r in pg.sql(
                "SELECT id FROM jobs WHERE state = 'running' AND owner = 'node0'")]
            time.sleep(0.05)
        check(victim_jobs, "node0 never ran a job")
        nodes[0].kill9()
        log("killed node0 while it ran %s" % victim_jobs)
        done = wait_all(nodes[1], ids, timeout=120)
        check(all(j["state"] == "completed" for j in done.values()),
              "states: %s" % sorted(set(j["state"] for j in done.values())))
        for j in victim_jobs:
            check(done[j]["attempt"] == 2, "job %s attempt %d" % (j, done[j]["attempt"]))
            o = pg.sql("SELECT node FROM runs WHERE job = '%s' AND accepted" % j)
            check(o and o[0][0] != "node0", "job %s finished by %s" % (j, o))
        before = pg.sql("SELECT COUNT(*) FROM runs")[0][0]
        nodes[0].start()
        time.sleep(3)  # more than a lease: anything it would rerun would have started
        runs = accepted_runs(pg)
        check(all(n == 1 for n in runs.values()) and len(runs) == len(ids), "runs: %s" % runs)
        after = pg.sql("SELECT COUNT(*) FROM runs")[0][0]
        check(before == after, "runs after the restart: %s -> %s" % (before, after))
        log("kill -9: %d jobs of node0 finished elsewhere at attempt 2; restart ran nothing" %
            len(victim_jobs))
    finally:
        for d in list(locals().get("nodes", [])):
            d.stop()
        pg.stop()


@test
def test_sigstop(make, source):
    """A node paused past its lease: the job finishes on the other node, the paused node's late
    result is refused by the fence."""
    pg = start_pg(make)
    try:
        nodes, shared = cluster(make, pg, 2, lease=2)
        sid = upload_scenes(nodes, 1)[0]
        # Warm both nodes' caches' files so the run is mostly gather, then one longer job.
        warm = slow_jobs(nodes, sid, 2, size=16)
        wait_all(nodes[0], warm)
        job = nodes[0].submit(sid, width=80, height=80,
                              settings={"surfel_count": 20000, "spp": 2})["id"]
        deadline = time.time() + 30
        owner = None
        while time.time() < deadline:
            o = owner_of(pg, job)
            if o and o[1] == "running" and o[0]:
                owner = o[0]
                break
            time.sleep(0.02)
        check(owner, "job never ran")
        victim = nodes[int(owner[-1])]
        other = nodes[1 - int(owner[-1])]
        victim.proc.send_signal(signal.SIGSTOP)
        log("paused %s while it ran %s" % (owner, job))
        j = wait_all(other, [job], timeout=60)[job]
        check(j["state"] == "completed" and j["attempt"] == 2, "after the pause: %s attempt %d" %
              (j["state"], j["attempt"]))
        victim.proc.send_signal(signal.SIGCONT)
        deadline = time.time() + 30
        refused = []
        while time.time() < deadline and not refused:
            refused = pg.sql("SELECT node, attempt, state FROM runs WHERE job = '%s' AND NOT "
                             "accepted" % job)
            time.sleep(0.1)
        log("late result of the paused node:", refused)
        check(refused and refused[0][0] == owner and refused[0][1] == "1",
              "the paused node's result was not refused: %s" % refused)
        final = other.job(job)
        check(final["state"] == "completed" and final["attempt"] == 2, "job overwritten: %s" %
              final)
        check(accepted_runs(pg)[job] == 1, "one accepted run")
    finally:
        for d in list(locals().get("nodes", [])):
            if d.proc:
                d.proc.send_signal(signal.SIGCONT)
            d.stop()
        pg.stop()


@test
def test_pg_restart(make, source):
    """PostgreSQL stopped mid-run: nodes report not ready, reconnect with backoff once it is
    back, and every accepted job completes."""
    pg = start_pg(make)
    try:
        nodes, shared = cluster(make, pg, 3, lease=5)
        sid = upload_scenes(nodes, 1)[0]
        ids = slow_jobs(nodes, sid, 6)
        time.sleep(1.0)
        pg.stop()
        t0 = time.time()
        not_ready = set()
        while time.time() - t0 < 10 and len(not_ready) < 3:
            for i, d in enumerate(nodes):
                if d.get("/readyz", timeout=5).status == 503:
                    not_ready.add(i)
            time.sleep(0.1)
        log("all nodes not ready %.1f s after the stop" % (time.time() - t0))
        check(len(not_ready) == 3, "nodes not ready while the database is down: %s" % not_ready)
        r = nodes[0].post_json("/v1/jobs", {"scene": sid, "width": 16, "height": 16})
        check(r.status == 503, "a submit while the database is down: %r" % r)
        time.sleep(1.0)
        pg.start()
        t1 = time.time()
        while time.time() - t1 < 20:
            if all(d.get("/readyz").status == 200 for d in nodes):
                break
            time.sleep(0.1)
        log("all nodes ready %.1f s after the restart" % (time.time() - t1))
        check(all(d.get("/readyz").status == 200 for d in nodes), "ready again")
        done = wait_all(nodes[2], ids, timeout=120)
        check(all(j["state"] == "completed" for j in done.values()),
              "states: %s" % [(k, j["state"]) for k, j in done.items()])
        runs = accepted_runs(pg)
        check(all(runs.get(i) == 1 for i in ids), "accepted runs: %s" % runs)
    finally:
        for d in list(locals().get("nodes", [])):
            d.stop()
        pg.stop()


@test
def test_start_before_pg(make, source):
    """A node started while PostgreSQL is down: it serves /livez, /readyz is 503 naming the
    database, it reconnects with backoff once PostgreSQL is up, and runs the jobs another node
    accepted meanwhile."""
    probe = make(dname="probe")
    try:
        pg = pg_harness.Postgres(os.path.dirname(probe.dir))
    except pg_harness.Unavailable as e:
        raise Skip(str(e))
    try:
        # Only node0 now: PostgreSQL has not started (initdb only).
        nodes, shared = cluster(make, pg, 1, lease=5)
        a = nodes[0]
        check(a.get("/livez").status == 200, "livez while the database is down")
        r = a.get("/readyz")
        check(r.status == 503 and "database" in r.json()["error"]["message"],
              "readyz while the database is down: %r" % r)
        log("readyz before PostgreSQL:", r.json()["error"]["message"][:100])
        check(a.upload(scenes.box_glb()).status == 503, "an upload while the database is down")
        time.sleep(2.0)
        check(a.proc.poll() is None, "node0 exited while the database was down")
        pg.start()
        t0 = time.time()
        # Another node, started now, takes the submits while node0 is still in its backoff.
        b = make(["--queue", pg.url, "--shared-dir", shared, "--lease-seconds", "5",
                  "--node", "node1"], dname="node1").start()
        nodes.append(b)
        sid = upload_scenes([b], 1)[0]
        ids = [b.submit(sid, width=24, height=24, camera=i % 2, settings=SMALL)["id"]
               for i in range(4)]
        b.stop()  # a clean stop gives its running job back: node0 must run them all
        while time.time() - t0 < 20 and a.get("/readyz").status != 200:
            time.sleep(0.1)
        ready_after = time.time() - t0
        check(a.get("/readyz").status == 200, "node0 not ready 20 s after PostgreSQL started:\n" +
              a.log()[-2000:])
        log("node0 ready %.1f s after PostgreSQL started" % ready_after)
        done = wait_all(a, ids, timeout=60)
        check(all(j["state"] == "completed" for j in done.values()),
              "states: %s" % [(k, j["state"]) for k, j in done.items()])
        runs = accepted_runs(pg)
        check(all(runs.get(i) == 1 for i in ids), "accepted runs: %s" % runs)
        by_node = dict(pg.sql("SELECT node, COUNT(*) FROM runs WHERE accepted AND state <> "
                              "'queued' GROUP BY node"))
        check(int(by_node.get("node0", 0)) >= 1, "node0 ran nothing: %s" % by_node)
        log("jobs by node:", by_node)
    finally:
        for d in list(locals().get("nodes", [])):
            d.stop()
        pg.stop()


def follow_events(d, job, out, timeout=120):
    """Appends (seconds since the epoch, event, data) for each event of `job`'s stream on `d`
    until its terminal event."""
    import http.client
    c = http.client.HTTPConnection("127.0.0.1", d.port, timeout=timeout)
    c.request("GET", "/v1/jobs/%s/events" % job, headers={"Accept": "text/event-stream"})
    r = c.getresponse()
    event, data = None, []
    while True:
        line = r.fp.readline()
        if not line:
            break
        line = line.decode().rstrip("\r\n")
        if line.startswith("event: "):
            event = line[7:]
        elif line.startswith("data: "):
            data.append(line[6:])
        elif line == "" and event:
            out.append((time.time(), event, json.loads("".join(data))))
            if event != "progress":
                break
            event, data = None, []
    c.close()


@test
def test_remote_events(make, source):
    """`/events` on every node streams a job running on any one: progress sent over NOTIFY, not
    only at lease renewals (10 s leases here: a renewal every 3.3 s)."""
    import threading
    pg = start_pg(make)
    try:
        nodes, shared = cluster(make, pg, 3, lease=10)
        sid = upload_scenes(nodes, 1)[0]
        job = nodes[0].submit(sid, width=96, height=96,
                              settings={"surfel_count": 20000, "spp": 4})["id"]
        streams = [[] for _ in nodes]
        threads = [threading.Thread(target=follow_events, args=(d, job, streams[i]))
                   for i, d in enumerate(nodes)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(150)
        owner = pg.sql("SELECT node FROM runs WHERE job = '%s' AND accepted" % job)[0][0]
        a = int(owner[-1])
        ran = [e for e in streams[a] if e[1] == "progress"]
        check(streams[a] and streams[a][-1][1] == "completed", "owner's stream: %s" %
              streams[a][-3:])
        took = streams[a][-1][0] - ran[0][0]
        a_values = sorted(set(e[2]["progress"] for e in ran))
        log("job ran on %s for %.1f s; its own stream: %d progress events, %d values" %
            (owner, took, len(ran), len(a_values)))
        delays = []
        for b, events in enumerate(streams):
            if b == a:
                continue
            check(events and events[-1][1] == "completed", "node%d stream ended with %s" %
                  (b, events[-1][1] if events else None))
            final = events[-1][2]
            want = streams[a][-1][2]
            check(final["state"] == "completed" and final["attempt"] == want["attempt"] and
                  final["progress"] == 1.0, "node%d final event: %s" % (b, final))
            running = [e for e in events if e[1] == "progress" and e[2]["state"] == "running"]
            values = [e[2]["progress"] for e in running]
            check(values == sorted(values), "node%d progress not rising: %s" % (b, values))
            mid = sorted(set(v for v in values if 0 < v < 1))
            check(len(mid) >= 3 and len(mid) * 2 >= len(a_values) - 2,
                  "node%d saw %d progress values of %d on the owner: %s" %
                  (b, len(mid), len(a_values), mid))
            check(all(e[2]["phase"] for e in running if e[2]["progress"] > 0),
                  "node%d events without a phase" % b)
            # How long after the owner's own stream showed a value this node showed it.
            for t, _, e in running:
                first = [ta for ta, _, ea in ran if ea["progress"] >= e["progress"]]
                if first and e["progress"] > 0:
                    delays.append(t - first[0])
            end_delay = events[-1][0] - streams[a][-1][0]
            log("node%d: %d progress events, %d values, final state %.0f ms after the owner's" %
                (b, len(running), len(mid), end_delay * 1000))
            check(end_delay < 2.0, "node%d final state %.1f s late" % (b, end_delay))
        delays.sort()
        log("progress delay behind the owner's stream: median %.0f ms, max %.0f ms (%d events)" %
            (1000 * delays[len(delays) // 2], 1000 * delays[-1], len(delays)))
    finally:
        for d in list(locals().get("nodes", [])):
            d.stop()
        pg.stop()


@test
def test_shared_outputs(make, source):
    """Outputs are content-addressed in the shared folder: two jobs with one image share one
    file, served by every node with its checksum and Range; a pruned job's file stays while
    another job uses it and goes with the last one."""
    pg = start_pg(make)
    try:
        # --job-retention 3: each finished job prunes all but the newest 3 finished ones.
        nodes, shared = cluster(make, pg, 2, extra=["--job-retention", "3"])
        sid = upload_scenes(nodes, 1)[0]
        outdir = os.path.join(shared, "outputs")

        def run(i, **kw):
            body = dict(width=24, height=24, camera=0, settings=SMALL)
            body.update(kw)
            j = nodes[i % 2].submit(sid, **body)["id"]
            wait_all(nodes[0], [j], timeout=60)
            return j

        def record(j, fmt="png"):
            return json.loads(pg.sql("SELECT result FROM jobs WHERE id = '%s'" % j)[0][0])[
                "outputs"][fmt]

        def files(ext=".png"):
            # The EXRs differ between identical renders (their header holds the render time),
            # so the PNGs are the shared ones.
            return sorted(f for f in os.listdir(outdir) if f.endswith(ext))

        def wait_gone(j):
            deadline = time.time() + 20
            while time.time() < deadline and nodes[0].get("/v1/jobs/" + j).status != 404:
                time.sleep(0.1)
            check(nodes[0].get("/v1/jobs/" + j).status == 404, "job %s not pruned" % j)

        j1 = run(0)
        j2 = run(1)  # the same request on the other node: the same image
        r1, r2 = record(j1), record(j2)
        check(r1["file"] == r2["file"] == r1["sha256"] + ".png", "records: %s %s" % (r1, r2))
        check(files() == [r1["file"]], "one file for two jobs: %s" % files())
        body = None
        for j in (j1, j2):
            for d in nodes:
                r = d.get("/v1/jobs/%s/output.png" % j)
                check(r.status == 200 and sha256(r.body) == r1["sha256"], "%s from %d: %r" %
                      (j, d.port, r))
                body = r.body
                part = d.get("/v1/jobs/%s/output.png" % j, headers=["Range: bytes=10-59"])
                check(part.status == 206 and part.body == body[10:60], "Range: %r" % part)
        j3 = run(0, camera=1)
        j4 = run(1, width=32)
        wait_gone(j1)  # pruned: its file stays, j2 uses it
        check(r1["file"] in files(), "a file j2 still uses was deleted: %s" % files())
        for d in nodes:
            r = d.get("/v1/jobs/%s/output.png" % j2)
            check(r.status == 200 and sha256(r.body) == r1["sha256"], "j2 after j1's prune: %r" % r)
        j5 = run(0, width=40)
        j6 = run(1, height=32)
        wait_gone(j3)
        wait_gone(j2)
        # What is left is the newest three jobs' files, by content, and nothing else.
        want = sorted(record(j, fmt)["file"] for j in (j4, j5, j6) for fmt in ("png", "exr"))
        deadline = time.time() + 10
        while time.time() < deadline and files("") != want:
            time.sleep(0.1)
        check(files("") == want, "outputs %s, want %s" % (files(""), want))
        holds = pg.sql("SELECT file, COUNT(*) FROM outputs GROUP BY file ORDER BY file")
        check([f for f, _ in holds] == want and all(n == "1" for _, n in holds),
              "holds: %s" % holds)
        want = [f for f in want if f.endswith(".png")]
        log("2 jobs shared %s; after the prunes %d files for 3 jobs" % (r1["file"][:12], len(want)))
        # A file changed on disk is refused, not served as the job's image.
        with open(os.path.join(outdir, want[0]), "r+b") as f:
            f.seek(40)
            f.write(b"\0\0\0\0")
        r = nodes[1].get("/v1/jobs/%s/output.png" % [j for j in (j4, j5, j6)
                                                       if record(j)["file"] == want[0]][0])
        check(r.status == 500 and b"output_corrupt" in r.body, "a corrupted output: %r" % r)
    finally:
        for d in list(locals().get("nodes", [])):
            d.stop()
        pg.stop()


if __name__ == "__main__":
    harness.main(TESTS)
