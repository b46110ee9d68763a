#!/usr/bin/env bash
# Scenes pay only for what they contain. Prints:
#  (a) Step I time and memory with cluster_sh=true vs false on a furnace whose radiance is
#      uniform (closed box + sphere, all emissive, albedo 0 and 0.5), with the Cornell box (varied
#      radiance) beside it: SH nodes, octree bytes, octree build time, peak memory.
#  (b) a room lit by a point light, without emitters vs with a 2 cm emitter: the time area-light
#      sampling adds to Step I and to the camera phase, and whether the emitter-as-surfels pass
#      runs at all (area_lights=surfels).
# Phase times are wall (median of the repeats); "CPU" is the render call's CPU time, steadier on
# shared cores. Usage: bench/pays_for_use.sh [build-dir] [repeats]   (threads 1)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
repeats=${2:-3}
pbgi="$build/client/pbgi"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
python3 examples/make_pays_for_use.py "$out/a05" 0.5 >/dev/null
python3 examples/make_pays_for_use.py "$out/a0" 0.0 >/dev/null

# render NAME SCENE SIZE settings...: `repeats` runs, stats in $out/NAME.<r>.json
render() {
    local name=$1 scene=$2 size=$3
    shift 3
    local sets=()
    for kv in "$@"; do sets+=(--set "$kv"); done
    for ((r = 0; r < repeats; ++r)); do
        "$pbgi" render "$scene" -o "$out/$name.exr" --width "$size" --height "$size" --threads 1 \
            "${sets[@]}" --stats "$out/$name.$r.json" 2>/dev/null
    done
}

summary() {
    python3 - "$out" "$repeats" "$@" <<'PY'
import json, statistics, sys
out, repeats, mode, names = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4:]
def load(name):
    runs = [json.load(open(f"{out}/{name}.{r}.json")) for r in range(repeats)]
    keys = {k for r in runs for k in r["timings_ms"]}
    t = {k: statistics.median(r["timings_ms"].get(k, 0.0) for r in runs) for k in keys}
    present = {k for k in keys if all(k in r["timings_ms"] for r in runs)}
    cpu = statistics.median(r["cpu_ms"]["render"] for r in runs)
    return t, runs[0]["counts"], max(r["peak_memory_bytes"] for r in runs) / 2**20, present, cpu
if mode == "sh":
    print(f"  {'scene, cluster_sh':34s} {'sh_area':>7s} {'sh_power':>8s} {'disk':>6s} "
          f"{'octree KiB':>10s} {'octree ms':>9s} {'bake ms':>8s} {'CPU ms':>8s} {'peak MiB':>8s}")
    for n in names:
        t, c, peak, _, cpu = load(n)
        print(f"  {n:34s} {int(c['nodes_sh_area']):7d} {int(c['nodes_sh_power']):8d} "
              f"{int(c['nodes_disk']):6d} {c['octree_bytes'] / 1024:10.1f} "
              f"{t['octree_build']:9.1f} {t['bake']:8.1f} {cpu:8.1f} {peak:8.1f}")
else:
    print(f"  {'scene, area_lights':34s} {'emissive':>8s} {'surfel_direct':>13s} "
          f"{'surfel_area_lights':>18s} {'camera phase':>12s} {'total':>8s} {'CPU':>8s}  (ms)")
    for n in names:
        t, c, peak, present, cpu = load(n)
        sal = f"{t['surfel_area_lights']:.1f}" if "surfel_area_lights" in present else "absent"
        print(f"  {n:34s} {int(c['emissive_triangles']):8d} {t['surfel_direct']:13.1f} "
              f"{sal:>18s} {t['gather']:12.1f} {t['total']:8.1f} {cpu:8.1f}")
PY
}

# A 16x16 image, so the render's CPU time is nearly all Step I.
echo "(a) Step I with and without SH clusters (16x16 image, threads 1, median of $repeats; furnace" \
    "50k surfels, direct_samples 1; Cornell 200k surfels, direct_samples 4)"
for sh in true false; do
    render "furnace_albedo0_sh=$sh" "$out/a0/furnace_sphere.gltf" 16 cluster_sh=$sh \
        surfel_count=50000 direct_samples=1
    render "furnace_albedo0.5_sh=$sh" "$out/a05/furnace_sphere.gltf" 16 cluster_sh=$sh \
        surfel_count=50000 direct_samples=1
    render "cornell_sh=$sh" examples/cornell.gltf 16 cluster_sh=$sh surfel_count=200000 \
        direct_samples=4
done
summary sh furnace_albedo0_sh=true furnace_albedo0_sh=false furnace_albedo0.5_sh=true \
    furnace_albedo0.5_sh=false cornell_sh=true cornell_sh=false

echo
echo "(b) no emitters vs a 2-triangle emitter (point light in both; 20k surfels, 96x96, threads 1," \
    "median of $repeats)"
for mode in sampled surfels; do
    render "point_lit_$mode" "$out/a05/point_lit.gltf" 96 area_lights=$mode surfel_count=20000
    render "tiny_emitter_$mode" "$out/a05/point_lit_tiny_emitter.gltf" 96 area_lights=$mode \
        surfel_count=20000
done
summary emit point_lit_sampled tiny_emitter_sampled point_lit_surfels tiny_emitter_surfels
