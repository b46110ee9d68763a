#!/usr/bin/env bash
# Renders examples/cornell.gltf at 256x256 with bounces 1 and 4 and prints each phase's time, the
# peak memory and gathers per second per thread. Usage: bench/cornell.sh [build-dir] [threads]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
threads=${2:-$(nproc)}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for bounces in 1 4; do
    "$build/client/pbgi" render examples/cornell.gltf -o "$out/b$bounces.exr" --width 256 \
        --height 256 --threads "$threads" --set bounces=$bounces --stats "$out/b$bounces.json" \
        2>/dev/null
    python3 - "$out/b$bounces.json" "$bounces" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
t, c = s["timings_ms"], s["counts"]
threads = s["threads"]
print(f"bounces={sys.argv[2]} threads={threads} surfels={int(c.get('surfels', 0))} "
      f"octree_nodes={int(c.get('octree_nodes', 0))} nodes_with_sh={int(c.get('nodes_with_sh', 0))}")
for k in ["load", "bvh", "surfel_placement", "surfel_direct", "octree_build"] + \
         sorted(k for k in t if k.startswith("bounce_")) + ["gather", "encode", "wall"]:
    if k in t:
        print(f"  {k:18s} {t[k]:10.1f} ms")
gathers = c.get("camera_gathers", 0) + c.get("surfel_gathers", 0)
gather_ms = t.get("gather", 0) + sum(v for k, v in t.items() if k.startswith("bounce_"))
if gather_ms > 0:
    print(f"  gathers            {int(gathers)} ({gathers / (gather_ms / 1000) / threads:.0f} per second per thread)")
print(f"  mean nodes visited {c.get('mean_nodes_visited', 0):.0f}, clusters splatted "
      f"{c.get('mean_clusters_splatted', 0):.0f}, surfels {c.get('mean_surfels_splatted', 0):.0f}, "
      f"exact near-field {c.get('mean_near_field_exact', 0):.1f}")
print(f"  peak memory        {s['peak_memory_bytes'] / 2**20:.0f} MiB (cloud "
      f"{c.get('cloud_bytes', 0) / 2**20:.1f} MiB, octree {c.get('octree_bytes', 0) / 2**20:.1f} MiB)")
PY
done
