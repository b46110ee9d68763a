#!/usr/bin/env python3
"""Prints what the geometry level of the point-cloud cache saves: a full bake (both cache levels
emptied first) against a relight (the same scene uploaded again with another emissive strength:
geometry hit, lit-cloud miss), each the median of N runs in one daemon. Not a test (no asserts on
time); run by hand:
  python3 tests/server/bench_relight.py --pbgid build/server/pbgid --source . --threads 2
"""
import argparse
import json
import os
import statistics
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from harness import Daemon  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pbgid", required=True)
    ap.add_argument("--source", default=".")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--size", type=int, default=32)
    ap.add_argument("--surfels", type=int, default=20000)
    ap.add_argument("--bounces", type=int, default=2)
    ap.add_argument("--threads", type=int, default=0)
    a = ap.parse_args()
    with open(os.path.join(a.source, "examples", "cornell.gltf")) as f:
        doc = json.load(f)
    light = next(m for m in doc["materials"] if "KHR_materials_emissive_strength" in
                 m.get("extensions", {}))

    def body(strength):
        light["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"] = strength
        return json.dumps(doc).encode()

    d = Daemon(a.pbgid, tempfile.mkdtemp(prefix="pbgid-bench-"),
               ["--threads", str(a.threads)] if a.threads else [])
    d.start()
    settings = {"surfel_count": a.surfels, "bounces": a.bounces}

    def render(strength):
        sid = d.upload(body(strength), "model/gltf+json").json()["id"]
        j = d.wait_job(d.submit(sid, width=a.size, height=a.size, settings=settings)["id"],
                       timeout=3600)
        assert j["state"] == "completed", j
        return j

    full, relit = [], []
    for i in range(a.runs):
        d.curl("/v1/cache", method="DELETE")
        s = 17.0 - i
        full.append(render(s))
        relit.append(render(s - 0.5))
        assert full[-1]["cache"]["geometry"] == "miss" and relit[-1]["cache"]["geometry"] == "hit"
    cache = d.get("/v1/cache").json()
    d.stop()

    def med(jobs, key, stats=False):
        vals = [(j["stats"]["timings_ms"] if stats else j["timings_ms"]).get(key, 0.0)
                for j in jobs]
        return statistics.median(vals)

    print("examples/cornell.gltf, %d surfels requested (%d placed), bounces %d, %d runs, "
          "threads %s" % (a.surfels, full[0]["stats"]["counts"]["surfels"], a.bounces, a.runs,
                          a.threads or "all"))
    print("%-9s %10s %10s %10s %10s" % ("median ms", "bake", "geometry", "lighting", "saved"))
    for label, jobs in (("full", full), ("relight", relit)):
        print("%-9s %10.1f %10.1f %10.1f %10.1f" % (
            label, med(jobs, "bake"), med(jobs, "bake_geometry"), med(jobs, "bake_lighting"),
            med(jobs, "bake_saved")))
    print("full bake stages (median ms): placement %.1f, octree %.1f, direct %.1f, bounce_1 %.1f"
          % (med(full, "surfel_placement", True), med(full, "octree_build", True),
             med(full, "surfel_direct", True), med(full, "bounce_1", True)))
    print("cache: lit %d entries %d bytes; geometry %d entries %d bytes" % (
        cache["entries"], cache["bytes"], cache["geometry"]["entries"],
        cache["geometry"]["bytes"]))


if __name__ == "__main__":
    main()
