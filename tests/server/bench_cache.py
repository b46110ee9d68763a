#!/usr/bin/env python3
"""Prints what the point-cloud cache saves: the same scene rendered from a second camera (memory
hit), after a daemon restart (disk hit), against the first job (miss). Not a test (no asserts on
time); run by hand:
  python3 tests/server/bench_cache.py --pbgid build/server/pbgid --scene examples/cornell.gltf \
      --size 128 --preset preview --threads 2
"""
import argparse
import json
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from harness import Daemon  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pbgid", required=True)
    ap.add_argument("--scene", required=True)
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--preset", default="preview")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--set", action="append", default=[], help="extra setting key=value")
    a = ap.parse_args()
    work = tempfile.mkdtemp(prefix="pbgid-bench-")
    d = Daemon(a.pbgid, work, ["--threads", str(a.threads)] if a.threads else [])
    d.start()
    with open(a.scene, "rb") as f:
        data = f.read()
    ctype = "model/gltf-binary" if data[:4] == b"glTF" else "model/gltf+json"
    sid = d.upload(data, ctype).json()["id"]
    settings = {"preset": a.preset}
    for kv in a.set:
        k, v = kv.split("=", 1)
        settings[k] = v
    rows = []

    def run(label, **fields):
        j = d.submit(sid, width=a.size, height=a.size, settings=settings, **fields)
        j = d.wait_job(j["id"], timeout=3600)
        t = j["timings_ms"]
        rows.append((label, j["cache"].get("point_cloud"), j["cache"].get("source"), t))
        return j

    first = run("first job, camera 0")
    run("second camera (look_at)", camera={"position": [0.4, 0.3, -0.6], "look_at": [0.28, 0.25, 0.3]})
    d.stop()
    d.start()
    run("after restart, camera 0")
    d.stop()
    print("scene %s, %dx%d, preset %s, surfels %s" % (
        os.path.basename(a.scene), a.size, a.size, a.preset,
        first["stats"]["counts"].get("surfels")))
    print("bake breakdown (ms):", json.dumps({k: round(v, 1) for k, v in
                                              first["stats"]["timings_ms"].items()}))
    print("%-26s %-5s %-7s %9s %9s %9s %9s %9s" % ("job", "cache", "source", "load", "bake",
                                                  "gather", "encode", "total"))
    for label, hit, source, t in rows:
        print("%-26s %-5s %-7s %9.1f %9.1f %9.1f %9.1f %9.1f" % (
            label, hit, source, t["load"], t["bake"], t["gather"], t["encode"], t["total"]))


if __name__ == "__main__":
    main()
