#!/usr/bin/env bash
# The big overload run of issue 7: N job submissions, P in parallel, each on its own connection,
# against a pbgid with --max-queue Q (one worker, 8x8 direct-only renders). Passes when every
# answer is a 202 or a 429/503 with Retry-After, every 202 is a distinct job that completes, the
# jobs listed equal the 202s, /livez keeps answering, and file handles and RSS come back. The CI
# version is the CTest test server.hardening_overload (300 submissions, 60 in parallel, queue 16).
#
# Usage: bench/overload.sh [build-dir] [N] [P] [Q]     (defaults: build 1000 200 50)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
export HARDENING_N=${2:-1000} HARDENING_P=${3:-200} HARDENING_QUEUE=${4:-50}
exec python3 tests/server/test_hardening.py --pbgid "$build/server/pbgid" --source . overload
