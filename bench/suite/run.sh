#!/usr/bin/env bash
# The bench suite: pbgi's presets (draft, preview, final, defaults) against Blender Cycles at equal
# error, cold (the CLI process) and warm (pbgid's next camera of a cached scene), on every suite
# scene at bounces 1 and 4. Writes bench/results/suite_<scene>_b<N>.csv and bench/results/suite.md.
# Needs Blender (Debian `blender`, 3.4) and a build of pbgi and pbgid. bench/suite/suite.py says
# exactly what is timed. Resumable: references are cached in build/bench/cache (by scene bytes,
# size, bounces, spp) and Cycles' ladder points in build/bench/suite/cycles; pbgi is always re-run.
#
# Usage: bench/suite/run.sh [--scenes a,b] [--bounces 1,4] [--presets draft,preview,final,defaults]
#            [--quick] [--large] [--size 128] [--ref-spp 4096] [--ref-threads 2] [--repeats 3]
#            [--build DIR | --pbgi EXE --pbgid EXE] [--compare EXE] [--no-warm] [--refs-only]
#            [--fresh-cycles] [--cycles-only] [--pt-ref glossy] [--pt-ref-seeds 4]
#            [--nice 10] [--md-only]
#   --scenes       comma-separated (default: cornell,cornell_small,bright_emitter,sun_room,
#                  indirect,interior,glossy,caustic; examples/<name>.gltf)
#   --large        also the 1M-triangle mesh (examples/make_large_mesh.py, made under build/bench/)
#   --quick        Cycles ladder 16/64/256 spp, adaptive 0.03/0.01, one run per point
#   --ref-spp      reference samples per pixel (default 4096; 2 threads, --ref-threads)
#   --repeats      runs per timed point, median kept; a point stops repeating past 10 s CPU
#   --build        where client/pbgi and server/pbgid are (default build)
#   --compare      the pbgi binary whose `compare --json` measures the errors (default: --pbgi)
#   --no-warm      skip the daemon (warm) measurement
#   --refs-only    only make the missing references (start them early, in the background)
#   --pt-ref       scenes whose pbgi rows are judged against pbgi's path tracer (the glTF BRDF),
#                  --pt-ref-seeds seeds of --ref-spp averaged; Cycles' ladder keeps its reference
#   --fresh-cycles re-time Cycles' ladder instead of reusing cached points
#   --cycles-only  only make the references and time Cycles' ladder (start it early, like
#                  --refs-only; the pbgi rows come later and reuse the cached points)
#   --nice         niceness of every render (default 10; 0 = none)
#   --md-only      rewrite bench/results/suite.md from the CSVs
set -euo pipefail
cd "$(dirname "$0")/../.."
case "${1:-}" in -h|--help) sed -n "2,/^set -e/{/^#/p}" "$0"; exit 0 ;; esac
exec python3 bench/suite/suite.py "$@"
