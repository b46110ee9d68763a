#!/usr/bin/env bash
# The 10,000 malformed uploads of issue 18: the ~2,700 hand-made bad GLB/glTF files and
# truncations of the CTest test server.hardening_malformed, plus 7,305 seeded random mutants of
# the box scene (a JSON field set to an odd value or removed, bytes overwritten, a cut with junk
# appended, a random header or chunk length). Passes when every malformed upload is a 4xx JSON
# error (a mutant that is valid by chance is stored, then deleted), /livez keeps answering, and
# file handles and RSS come back near their baseline. Prints one MALFORMED line with the figures;
# the seed it prints reproduces the mutants.
#
# Usage: bench/malformed.sh [build-dir] [mutants] [seed]     (defaults: build 7305 random)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
export HARDENING_MUTANTS=${2:-7305}
[ -n "${3:-}" ] && export HARDENING_SEED=$3
exec python3 tests/server/test_hardening.py --pbgid "$build/server/pbgid" --source . malformed
