#!/usr/bin/env bash
# NDPBGI figures: on the glossy bench scenes (bench/make_nd_scenes.py: a metal panel lit by a spot
# beside diffuse walls; the Cornell box with a rough metal floor), relMSE of nondiffuse=black and
# =vmf against a path-traced reference, on the view of diffuse surfaces only (camera 1) and on
# the whole image (camera 0, whose glossy surfaces the camera side shades); the bake and gather
# time and the memory vmf adds; bytes per glossy surfel; lobe evaluations per second; and that
# the diffuse Cornell box costs the same with either setting (both are `off` there).
#
# Usage: bench/glossy.sh [build-dir] [threads] [size] [reference-spp]
#   BASELINE=/path/to/old/pbgi bench/glossy.sh   also times the diffuse box with an older CLI
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
build="${1:-$here/../build}"
threads="${2:-2}"
size="${3:-96}"
ref_spp="${4:-4096}"
pbgi="$build/client/pbgi"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
python3 "$here/make_nd_scenes.py" "$tmp" >/dev/null

field() {  # field FILE.json dotted.key
    python3 -c "import json,sys; d=json.load(open(sys.argv[1]))
for k in sys.argv[2].split('.'): d=d.get(k, {}) if isinstance(d, dict) else {}
print(d if d != {} else 0)" "$1" "$2"
}
render() {  # render SCENE CAMERA OUT.exr STATS.json [--set k=v]...
    local scene="$1" cam="$2" out="$3" stats="$4"
    shift 4
    /usr/bin/time -f "%M" -o "$stats.rss" "$pbgi" render "$scene" --camera "$cam" -o "$out" \
        --width "$size" --height "$size" --threads "$threads" --stats "$stats" "$@" >/dev/null 2>&1
}

echo "NDPBGI bench: ${size}x${size}, $threads threads, reference ${ref_spp} spp path tracer"
for scene in glossy_panel cornell_glossy; do
    for cam in 1 0; do
        render "$tmp/$scene.gltf" "$cam" "$tmp/ref.exr" "$tmp/ref.json" \
            --set method=pathtrace --spp "$ref_spp"
        for mode in black vmf; do
            render "$tmp/$scene.gltf" "$cam" "$tmp/$mode.exr" "$tmp/$mode.json" \
                --set nondiffuse=$mode --spp 4
            "$pbgi" compare "$tmp/$mode.exr" "$tmp/ref.exr" --json >"$tmp/$mode.cmp"
        done
        view=$([ "$cam" = 1 ] && echo "diffuse view" || echo "whole image ")
        printf '%-15s %s  relMSE black %.3e  vmf %.3e  (ratio %.3f)\n' "$scene" "$view" \
            "$(field "$tmp/black.cmp" rel_mse)" "$(field "$tmp/vmf.cmp" rel_mse)" \
            "$(python3 -c "print($(field "$tmp/vmf.cmp" rel_mse) / $(field "$tmp/black.cmp" rel_mse))")"
    done
    # Costs, from the whole-image renders just made (camera 0).
    b="$tmp/black.json" v="$tmp/vmf.json"
    python3 - "$b" "$v" "$tmp/black.json.rss" "$tmp/vmf.json.rss" <<'EOF'
import json, sys
b, v = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
rb, rv = int(open(sys.argv[3]).read().split()[-1]), int(open(sys.argv[4]).read().split()[-1])
bt, vt, bc, vc = b["timings_ms"], v["timings_ms"], b["counts"], v["counts"]
g = vc.get("glossy_surfels", 0)
print("  glossy surfels %d of %d; lobes %d (%.2f per surfel); nodes with lobes %d, SH fallbacks %d"
      % (g, vc["surfels"], vc.get("glossy_lobes", 0), vc.get("glossy_lobes", 0) / max(g, 1),
         vc.get("nodes_lobes", 0), vc.get("nodes_lobe_sh_fallback", 0)))
print("  HRA fit error (relative L2, specular, %d surfels) %.3f, energy ratio %.4f"
      % (vc.get("hra_fit_measured", 0), vc.get("hra_fit_error", 0), vc.get("hra_fit_energy", 0)))
print("  bake %.0f -> %.0f ms (glossy_fit %.0f ms)  gather %.0f -> %.0f ms  total %.0f -> %.0f ms"
      % (bt.get("bake", 0), vt.get("bake", 0), vt.get("glossy_fit", 0), bt["gather"], vt["gather"],
         bt["total"], vt["total"]))
cloud = vc.get("glossy_bytes", 0)
tree = vc.get("octree_lobe_bytes", 0)
print("  memory added: cloud %.0f KiB + octree %.0f KiB = %.1f bytes per glossy surfel "
      "(cloud alone %.1f); peak RSS %d -> %d MiB"
      % (cloud / 1024, tree / 1024, (cloud + tree) / max(g, 1), cloud / max(g, 1), rb // 1024,
         rv // 1024))
EOF
done

echo "diffuse examples/cornell.gltf (nondiffuse is off): same time and memory either way"
for mode in black vmf; do
    render "$here/../examples/cornell.gltf" 0 "$tmp/d_$mode.exr" "$tmp/d_$mode.json" \
        --set nondiffuse=$mode
done
if [ -n "${BASELINE:-}" ]; then
    /usr/bin/time -f "%M" -o "$tmp/d_base.json.rss" "$BASELINE" render \
        "$here/../examples/cornell.gltf" -o "$tmp/d_base.exr" --width "$size" --height "$size" \
        --threads "$threads" --stats "$tmp/d_base.json" >/dev/null 2>&1
fi
python3 - "$tmp" <<'EOF'
import json, os, sys
t = sys.argv[1]
for name in ["black", "vmf", "base"]:
    p = os.path.join(t, "d_%s.json" % name)
    if not os.path.exists(p):
        continue
    d = json.load(open(p))
    rss = int(open(p + ".rss").read().split()[-1]) // 1024
    c = d["counts"]
    print("  %-5s nondiffuse=%s total %.0f ms gather %.0f ms cloud %d B octree %d B RSS %d MiB"
          % (name, c.get("nondiffuse", "-"), d["timings_ms"]["total"], d["timings_ms"]["gather"],
             c["cloud_bytes"], c["octree_bytes"], rss))
EOF
if cmp -s <("$pbgi" compare "$tmp/d_black.exr" "$tmp/d_vmf.exr" --json | grep '"rmse"') \
    <(echo '  "rmse": 0.0,'); then
    echo "  images identical"
else
    "$pbgi" compare "$tmp/d_black.exr" "$tmp/d_vmf.exr" --json | grep rmse
fi

if [ -x "$build/bench/pbgi_vmf_bench" ]; then
    echo "micro-benchmark (one thread): $("$build/bench/pbgi_vmf_bench" 50)"
fi
