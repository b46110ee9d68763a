#!/usr/bin/env bash
# Long libFuzzer run of every harness in tests/fuzz (GLB/glTF loader, settings parser,
# point-cloud cache-file decoder), one after another, each for the given time (default 4 h).
# The grown corpus persists in build-fuzz/corpus-long/<target>/ and crashing inputs land in
# build-fuzz/artifacts/. Needs clang and libclang-rt-14-dev (deploy/install-deps.sh).
#
#   bench/fuzz.sh [seconds-per-target]        e.g. bench/fuzz.sh 600  (10 min each, as in CI)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds="${1:-14400}"
export PBGI_FUZZ_CORPUS="${PBGI_FUZZ_CORPUS:-$root/build-fuzz/corpus-long}"
exec bash "$root/tests/fuzz/run_short.sh" "$seconds" "$root/build-fuzz"
