"""Cluster figures for docs/cluster.md (issue 17): throughput in jobs/min with 1, 2 and 3 nodes at
one thread each (warm: one scene whose cloud is baked; cold: every job a new scene, so every job
bakes), the claim latency the nodes log, one node on SQLite against one on PostgreSQL for the
database's cost on a tiny job, and pgbench claims/s on the jobs table.

    python3 tests/cluster/bench_cluster.py --pbgid build/server/pbgid --client build/client/pbgi \
        --source . [--jobs 60]
Run under `nice -n 19` on a shared machine; figures are medians of what it prints.
"""
import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "server"))
sys.path.insert(0, HERE)
import harness  # noqa: E402
import pg_harness  # noqa: E402
import scenes  # noqa: E402
from test_cluster import wait_all  # noqa: E402

TINY = {"surfel_count": 3000}


def run_mix(pbgid, work, pg, n_nodes, n_jobs, cold, tag):
    shared = os.path.join(work, "shared-" + tag)
    os.makedirs(shared)
    nodes = []
    for i in range(n_nodes):
        args = ["--workers", "1"]
        if pg:
            args += ["--queue", pg.url, "--shared-dir", shared, "--node", "%s-%d" % (tag, i)]
        nodes.append(harness.Daemon(pbgid, work, args, "%s-node%d" % (tag, i)).start())
    try:
        if cold:
            sids = [nodes[i % n_nodes].upload(scenes.box_glb(emission=2.0 + 0.01 * i)).json()["id"]
                    for i in range(n_jobs)]
        else:
            sid = nodes[0].upload(scenes.box_glb()).json()["id"]
            wait_all(nodes[0], [nodes[0].submit(sid, width=24, height=24, settings=TINY)["id"]])
            for d in nodes[1:]:  # each node's memory cache warm too
                wait_all(d, [d.submit(sid, width=24, height=24, settings=TINY)["id"]])
            sids = [sid] * n_jobs
        t0 = time.time()
        ids = [nodes[i % n_nodes].submit(sids[i], width=24, height=24, camera=i % 2,
                                         settings=TINY)["id"] for i in range(n_jobs)]
        done = wait_all(nodes[0], ids, timeout=600)
        wall = time.time() - t0
        assert all(j["state"] == "completed" for j in done.values())
        queued = statistics.median(j["timings_ms"]["queued"] for j in done.values())
        total = statistics.median(j["timings_ms"]["total"] for j in done.values())
        claims = []
        for d in nodes:
            with open(d.log_path) as f:
                claims += [float(m) for m in re.findall(r"claimed job \w+ \(attempt \d+\) in "
                                                        r"([0-9.]+) ms", f.read())]
        return {"jobs_per_min": 60.0 * n_jobs / wall, "median_run_ms": total,
                "median_queued_ms": queued,
                "median_claim_ms": statistics.median(claims) if claims else None}
    finally:
        for d in nodes:
            d.stop()


def pgbench(pg, work, name, text, clients, seconds=10, rows=30000):
    """pgbench over `text` against a jobs table holding `rows` queued jobs: (tps, ms/execution)."""
    pg.sql("DELETE FROM jobs WHERE id LIKE 'bench%'")
    pg.sql("INSERT INTO jobs (id, scene, state, priority, attempt, request, result, created_ms, "
           "started_ms, finished_ms) SELECT 'bench' || g, 's', 'queued', 50, 0, '{}', '{}', 0, 0, 0"
           " FROM generate_series(1, %d) g" % rows)
    script = os.path.join(work, name + ".sql")
    with open(script, "w") as f:
        f.write(text)
    r = subprocess.run([os.path.join(pg_harness.PG_BIN, "pgbench"), "-n", "-h", "127.0.0.1", "-p",
                        str(pg.port), "-U", "pbgi", "-M", "extended", "-c", str(clients), "-j", "2", "-T",
                        str(seconds), "-f", script, "pbgi"], capture_output=True, text=True)
    tps = re.search(r"tps = ([0-9.]+)", r.stdout)
    lat = re.search(r"latency average = ([0-9.]+) ms", r.stdout)
    pg.sql("DELETE FROM jobs WHERE id LIKE 'bench%'")
    pg.sql("DELETE FROM runs WHERE job LIKE 'bench%'")
    if not tps:
        return r.stdout + r.stderr
    return float(tps.group(1)), float(lat.group(1)) if lat else None


# The statements of one claim, and of a whole tiny job's life as a node runs them (claim, start,
# finish with its run record and NOTIFY; a tiny job ends before its first renewal).
CLAIM = ("UPDATE jobs SET state = 'running', attempt = attempt + 1, owner = 'bench', "
         "lease_until = now() + interval '10 s' WHERE id = (SELECT id FROM jobs WHERE "
         "state = 'queued' ORDER BY priority DESC, seq LIMIT 1 FOR UPDATE SKIP LOCKED) "
         "RETURNING id \\gset\n")
LIFECYCLE = (CLAIM +
             "UPDATE jobs SET started_ms = 1, result = '{}' WHERE id = :id AND attempt = 1 "
             "AND owner = 'bench' AND state = 'running';\n"
             "BEGIN;\n"
             "UPDATE jobs SET state = 'completed', result = '{}', finished_ms = 2, owner = NULL, "
             "lease_until = NULL WHERE id = :id AND attempt = 1 AND owner = 'bench' AND "
             "state = 'running';\n"
             "INSERT INTO runs VALUES (:id, 1, 'bench', 'completed', true, 2);\n"
             "SELECT pg_notify('pbgi_jobs', :id);\n"
             "COMMIT;\n")
# One progress NOTIFY as the lease loop sends it (4 a second per running job while it changes).
PAYLOAD = ('{"attempt":1,"cache":{"point_cloud":"hit"},"id":"0123456789abcdef0123456789abcdef",'
           '"node":"node0","phase":"gathering","progress":0.4375,"state":"running"}')
PROGRESS = ("BEGIN;\nSET LOCAL synchronous_commit = off;\n"
            "SELECT pg_notify('pbgi_jobs', '%s');\nCOMMIT;\n" % PAYLOAD)
# A content-addressed output's hold (two per job: png and exr), as hold_output runs it.
HOLD = ("\\set f random(1, 1000000000)\n"
        "BEGIN;\nSET LOCAL synchronous_commit = off;\n"
        "SELECT pg_advisory_xact_lock(1885497711, :f);\n"
        "INSERT INTO outputs VALUES ('f' || :f, 'bench' || :f) ON CONFLICT DO NOTHING;\n"
        "COMMIT;\n")


def run_nodes(a, work, pg):
    print("sqlite 1 node warm:", run_mix(a.pbgid, work, None, 1, a.jobs, False, "sq"), flush=True)
    for n in [int(x) for x in a.nodes.split(",")]:
        for cold in (False, True):
            r = run_mix(a.pbgid, work, pg, n, a.jobs, cold, "pg%d%s" % (n, "c" if cold else "w"))
            print("postgres %d node(s) %s:" % (n, "cold" if cold else "warm"), r, flush=True)
    sizes = [os.path.getsize(os.path.join(dp, f)) for dp, _, fs in os.walk(work) for f in fs
             if f.endswith(".pbpc")]
    print("cloud file bytes (median):", statistics.median(sizes) if sizes else None, flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pbgid", required=True)
    ap.add_argument("--client", default="")
    ap.add_argument("--source", default=".")
    ap.add_argument("--jobs", type=int, default=60)
    ap.add_argument("--nodes", default="1,2,3")
    ap.add_argument("--pgbench-only", action="store_true")
    a = ap.parse_args()
    work = tempfile.mkdtemp(prefix="pbgi-bench-cluster-")
    pg = pg_harness.Postgres(work).start()
    try:
        if not a.pgbench_only:
            run_nodes(a, work, pg)
        else:  # a node creates the tables
            harness.Daemon(a.pbgid, work, ["--queue", pg.url], "schema").start().stop()
        for clients in (1, 8):
            print("pgbench claim, %d clients (tps, ms):" % clients,
                  pgbench(pg, work, "claim", CLAIM, clients), flush=True)
            print("pgbench tiny-job database life, %d clients (tps, ms):" % clients,
                  pgbench(pg, work, "life", LIFECYCLE, clients), flush=True)
            print("pgbench progress NOTIFY, %d clients (tps, ms):" % clients,
                  pgbench(pg, work, "progress", PROGRESS, clients), flush=True)
            print("pgbench output hold, %d clients (tps, ms):" % clients,
                  pgbench(pg, work, "hold", HOLD, clients), flush=True)
        pg.sql("DELETE FROM outputs WHERE job LIKE 'bench%'")
    finally:
        pg.stop()
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
