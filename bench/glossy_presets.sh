#!/usr/bin/env bash
# Glossy receivers at the presets (issue 13): examples/glossy.gltf and, for the 1.5x relMSE goal,
# the diffuse examples/cornell.gltf, both at SIZE^2, bounces 1, one thread, against converged
# path-traced references of our own renderer (Cycles' Principled v1 differs from the glTF BRDF by
# model: a ~1.6e-3 relMSE floor on this scene). Prints per preset: CPU s (user+sys of the whole
# `pbgi render`), relMSE, worst 8x8 / 16x16 block, p90 8x8 block, fireflies.
#
# Usage: bench/glossy_presets.sh [build-dir] [size] [reference-spp] [scenes...]
#   REF_DIR=dir keeps the references between runs (made once per scene/size/spp; 2 threads);
#   REF_SEEDS=N averages N path-traced seeds of reference-spp each (oiiotool).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
build="${1:-$here/../build}"
size="${2:-128}"
ref_spp="${3:-4096}"
shift $(( $# < 3 ? $# : 3 ))
scenes=("$@")
[ $# -gt 0 ] || scenes=(glossy cornell)
pbgi="$build/client/pbgi"
ref_dir="${REF_DIR:-$build/bench/glossy_refs}"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
mkdir -p "$ref_dir"
for scene in "${scenes[@]}"; do
    gltf="$here/../examples/$scene.gltf"
    ref="$ref_dir/${scene}_${size}_b1_${ref_spp}x${REF_SEEDS:-1}.exr"
    if [ ! -f "$ref" ]; then
        # REF_SEEDS seeds of ref_spp each, averaged (a render takes at most 2^26 samples: 4096
        # spp at 128^2; docs/glossy.md's glossy reference is REF_SEEDS=4).
        parts=()
        for ((k = 0; k < ${REF_SEEDS:-1}; ++k)); do
            "$pbgi" render "$gltf" -o "$out/ref_$k.exr" --width "$size" --height "$size" \
                --threads 2 -q --method pathtrace --spp "$ref_spp" --set bounces=1 \
                --set seed=$((7 + k))
            parts+=("$out/ref_$k.exr")
            [ "$k" -gt 0 ] && parts+=(--add)
        done
        oiiotool "${parts[@]}" --mulc "$(python3 -c "print(1 / ${REF_SEEDS:-1})")" -d float \
            -o "$ref"
    fi
    for preset in draft preview final; do
        img="$out/${scene}_$preset.exr"
        cpu=$( { /usr/bin/time -f "%U %S" "$pbgi" render "$gltf" -o "$img" --width "$size" \
            --height "$size" --threads 1 -q --preset "$preset" --set bounces=1 ${EXTRA:-} \
            >/dev/null; } 2>&1 | tail -1 | awk '{print $1 + $2}')
        "$pbgi" compare "$img" "$ref" --json >"$out/cmp.json"
        python3 - "$out/cmp.json" "$scene" "$preset" "$cpu" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
b8, b16 = c.get("block_8", {}), c.get("block_16", {})
print("%-8s %-8s cpu %6.2f s  relMSE %.3e  block8 %5.1f%% (%s,%s)  block16 %5.1f%%  p90 %5.1f%%  fireflies %d"
      % (sys.argv[2], sys.argv[3], float(sys.argv[4]), c["rel_mse"], 100 * b8.get("worst", 0),
         b8.get("worst_at", ["?"])[0], b8.get("worst_at", ["?", "?"])[1], 100 * b16.get("worst", 0), 100 * b8.get("p90", 0),
         c.get("fireflies", -1)))
PY
        [ -n "${KEEP:-}" ] && cp "$img" "$KEEP/${scene}_$preset.exr"
    done
done
