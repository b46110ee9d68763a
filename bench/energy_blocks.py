#!/usr/bin/env python3
"""Worst 8x8 block, p90 block and relMSE at one preset on the suite scenes, for two pbgi
binaries, against the Cycles references bench/suite/run.sh cached (build/bench/cache; make them
with `bench/suite/run.sh --refs-only --bounces 1 [--ref-spp N]`). CPU time = user + sys of the
whole `pbgi render` (one thread), the median of --repeats runs.

Usage: bench/energy_blocks.py BASE_PBGI NEW_PBGI [--preset preview] [--scenes a,b] [--repeats 3]
                              [--set key=value ...]
"""
import argparse
import glob
import json
import os
import re
import resource
import statistics
import subprocess
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cpu_run(cmd):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("base")
    ap.add_argument("new")
    ap.add_argument("--preset", default="preview")
    ap.add_argument("--scenes", default="cornell,cornell_small,interior,sun_room,indirect,"
                    "bright_emitter,glossy")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--spp", default="*")
    a = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="energy_blocks_")
    print("| scene | binary | CPU s | relMSE | worst 8x8 | p90 8x8 | worst 16x16 |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name in a.scenes.split(","):
        pattern = re.compile(r"cycles_%s_[0-9a-f]{12}_128_b1_%sspp\.exr$" % (
            re.escape(name), "[0-9]+" if a.spp == "*" else a.spp))
        refs = sorted(p for p in glob.glob(os.path.join(ROOT, "build", "bench", "cache", "*.exr"))
                      if pattern.search(os.path.basename(p)))
        if not refs:
            print("| %s | no reference | | | | | |" % name)
            continue
        scene = os.path.join(ROOT, "examples", name + ".gltf")
        for label, exe in (("base", a.base), ("new", a.new)):
            out = os.path.join(tmp, "%s_%s.exr" % (name, label))
            cmd = ["nice", "-n", "19", exe, "render", scene, "-o", out, "--width", "128",
                   "--height", "128", "--threads", "1", "--set", "bounces=1", "--set",
                   "preset=" + a.preset]
            for kv in a.set:
                cmd += ["--set", kv]
            cpus = [cpu_run(cmd) for _ in range(a.repeats)]
            r = subprocess.run([a.new, "compare", out, refs[-1], "--json"], capture_output=True,
                               text=True, check=True)
            m = json.loads(r.stdout)
            print("| %s | %s | %.2f | %.3e | %.3f | %.3f | %.3f |" % (
                name, label, statistics.median(cpus), m["rel_mse"], m["block_8"]["worst"],
                m["block_8"]["p90"], m["block_16"]["worst"]), flush=True)


if __name__ == "__main__":
    main()
