#!/usr/bin/env bash
# The speed/accuracy trade: renders a scene with a sweep of PBGI settings and the path tracer at an
# spp ladder, compares each image against a converged path-traced reference (cached), and writes
# bench/results/trade_<scene>.csv, .svg and .md (Pareto table, speed ratio at equal error).
# Time is the render call's CPU time from `--stats` (steadier than wall time on shared cores).
#
# Usage: bench/trade/run.sh [--scene cornell|interior|large] [--quick] [--size N]
#                           [--threads N] [--repeats N] [--ref-spp N] [--build DIR]
#   --scene    cornell (default), interior (examples/interior.gltf) or large (a 1M+ triangle GLB
#              made on demand by examples/make_large_mesh.py under build/bench/)
#   --quick    64x64, 1024-spp reference, a handful of points, one run each (a smoke test, ~1 min)
#   --size     image width = height (default 128)
#   --threads  render threads for timed runs (default 1: under load two renders on the shared
#              cores are more comparable single-threaded; the reference uses all cores)
#   --repeats  runs per point; the median time is kept (default 3; points slower than 5 s run once)
#   --ref-spp  reference samples per pixel (default 4096)
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)

scene=cornell quick=0 size=128 threads=1 repeats=3 ref_spp=4096 build=build
while [ $# -gt 0 ]; do
    case "$1" in
        --scene) scene=$2; shift 2 ;;
        --quick) quick=1; shift ;;
        --size) size=$2; shift 2 ;;
        --threads) threads=$2; shift 2 ;;
        --repeats) repeats=$2; shift 2 ;;
        --ref-spp) ref_spp=$2; shift 2 ;;
        --build) build=$2; shift 2 ;;
        -h|--help) sed -n 2,18p "$0"; exit 0 ;;
        *) echo "unknown argument $1" >&2; exit 2 ;;
    esac
done
if [ "$quick" = 1 ]; then
    size=64 ref_spp=1024 repeats=1
fi
pbgi="$root/$build/client/pbgi"
[ -x "$pbgi" ] || { echo "no $pbgi: build first (cmake --build $build -j1)" >&2; exit 2; }

work="$root/$build/bench/trade_$scene"
cache="$root/$build/bench/cache"
mkdir -p "$work" "$cache" "$root/bench/results"

case "$scene" in
    cornell) file="$root/examples/cornell.gltf" ;;
    interior) file="$root/examples/interior.gltf" ;;
    large)
        file="$root/$build/bench/large_mesh.glb"
        [ -f "$file" ] || python3 "$root/examples/make_large_mesh.py" "$file"
        ;;
    *) echo "unknown scene $scene" >&2; exit 2 ;;
esac

# The sweep: one point per line, "label<TAB>settings". All points render bounces=1 unless they say
# otherwise; the reference has the same bounce count (the trade is measured at bounces 1).
# One knob at a time around the defaults, then the presets, then combinations aimed at the front.
pbgi_points() {
    cat <<'EOF'
defaults	
preset=draft	preset=draft
preset=preview	preset=preview
preset=final	preset=final
surfel_count=5k	surfel_count=5000
surfel_count=15k	surfel_count=15000
surfel_count=30k	surfel_count=30000
surfel_count=120k	surfel_count=120000
max_solid_angle=0.01	max_solid_angle=0.01
max_solid_angle=0.1	max_solid_angle=0.1
max_solid_angle=0.3	max_solid_angle=0.3
microbuffer_res=4	microbuffer_res=4
microbuffer_res=6	microbuffer_res=6
microbuffer_res=12	microbuffer_res=12
leaf_size=4	leaf_size=4
leaf_size=32	leaf_size=32
cluster_sh=false	cluster_sh=false
area_lights=surfels	area_lights=surfels
direct_samples=4	direct_samples=4
direct_samples=1	direct_samples=1
gather_spacing=1	gather_spacing=1
gather_spacing=4	gather_spacing=4
spp=4	spp=4
spp=4,ds1,gs4	spp=4 gather_spacing=4 direct_samples=1
spp=4,ds1,gs4,15k,res6,cut0.1	spp=4 gather_spacing=4 direct_samples=1 surfel_count=15000 microbuffer_res=6 max_solid_angle=0.1
spp=16,ds1,gs4	spp=16 gather_spacing=4 direct_samples=1
spp=16,ds1,gs8,15k,res6,cut0.1	spp=16 gather_spacing=8 direct_samples=1 surfel_count=15000 microbuffer_res=6 max_solid_angle=0.1
spp=16,ds1,gs16,5k,res4,cut0.3	spp=16 gather_spacing=16 direct_samples=1 surfel_count=5000 microbuffer_res=4 max_solid_angle=0.3
spp=36,ds1,gs8,15k,res6,cut0.1	spp=36 gather_spacing=8 direct_samples=1 surfel_count=15000 microbuffer_res=6 max_solid_angle=0.1
spp=64,ds1,gs16,5k,res4,cut0.3	spp=64 gather_spacing=16 direct_samples=1 surfel_count=5000 microbuffer_res=4 max_solid_angle=0.3
spp=1,ds1,gs3,5k,res4,cut0.3	gather_spacing=3 direct_samples=1 surfel_count=5000 microbuffer_res=4 max_solid_angle=0.3
EOF
}
pt_ladder="4 8 16 32 64 128 256 512"
if [ "$quick" = 1 ]; then
    pbgi_points() {
        printf 'defaults\t\npreset=draft\tpreset=draft\npreset=preview\tpreset=preview\n'
        printf 'spp=4,gs4,ds1\tspp=4 gather_spacing=4 direct_samples=1\n'
    }
    pt_ladder="4 16 64 256"
fi

# The reference: the path tracer at ref_spp, all cores, cached by scene content and size.
scene_hash=$(sha256sum "$file" | cut -c1-12)
ref="$cache/ref_${scene}_${scene_hash}_${size}_b1_${ref_spp}spp.exr"
if [ ! -f "$ref" ]; then
    echo "reference: path tracer ${ref_spp} spp at ${size}x${size} (cached as $ref)" >&2
    "$pbgi" render "$file" -o "$ref.tmp.exr" --width "$size" --height "$size" \
        --set method=pathtrace --set spp="$ref_spp" --set bounces=1 --set seed=7 \
        --stats "$ref.json" 2>/dev/null
    mv "$ref.tmp.exr" "$ref"
fi

# Renders one point `repeats` times (once if the first run takes over 5 s) and compares it.
# Appends "kind<TAB>label<TAB>settings<TAB>stats files (comma-separated)<TAB>compare json".
manifest="$work/manifest.tsv"
: >"$manifest"
run_point() {
    local kind=$1 label=$2 settings=$3 id=$4
    local sets=() stats_list="" n=$repeats
    for kv in $settings; do sets+=(--set "$kv"); done
    for ((r = 0; r < n; ++r)); do
        "$pbgi" render "$file" -o "$work/$id.exr" --width "$size" --height "$size" \
            --threads "$threads" --set bounces=1 "${sets[@]}" --stats "$work/$id.$r.json" \
            2>/dev/null
        stats_list+="${stats_list:+,}$work/$id.$r.json"
        if [ "$r" = 0 ] && python3 -c 'import json,sys; sys.exit(0 if json.load(open(sys.argv[1]))["cpu_ms"]["render"] > 5000 else 1)' "$work/$id.0.json"; then
            n=1
        fi
    done
    "$pbgi" compare "$work/$id.exr" "$ref" --json >"$work/$id.compare.json" || true
    printf '%s\t%s\t%s\t%s\t%s\n' "$kind" "$label" "$settings" "$stats_list" \
        "$work/$id.compare.json" >>"$manifest"
    python3 - "$work/$id.compare.json" "$work/$id.0.json" "$kind" "$label" <<'PY' >&2
import json, sys
m, s = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
print(f"  {sys.argv[3]:9s} {sys.argv[4]:40s} CPU {s['cpu_ms']['render']/1000:7.2f} s  "
      f"wall {s['timings_ms']['total']/1000:7.2f} s  relMSE {m['rel_mse']:.3e}")
PY
}

echo "trade on $scene (${size}x${size}, threads $threads, repeats $repeats, reference $ref_spp spp)" >&2
i=0
while IFS=$'\t' read -r label settings; do
    run_point pbgi "$label" "$settings" "pbgi_$i"
    i=$((i + 1))
done < <(pbgi_points)
for spp in $pt_ladder; do
    run_point pathtrace "pt spp=$spp" "method=pathtrace spp=$spp" "pt_$spp"
done

suffix=""
[ "$quick" = 1 ] && suffix="_quick"
python3 "$root/bench/trade/aggregate.py" "$manifest" \
    --csv "$root/bench/results/trade_${scene}${suffix}.csv" \
    --svg "$root/bench/results/trade_${scene}${suffix}.svg" \
    --md "$root/bench/results/trade_${scene}${suffix}.md" \
    --title "$scene, ${size}x${size}, bounces 1, threads $threads, reference PT $ref_spp spp"
