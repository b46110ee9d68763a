#!/usr/bin/env bash
# The long kill -9 soak of issue 7: starts a real pbgid on 127.0.0.1 (free port, temporary data
# folder), keeps a client submitting small renders, and kills the daemon with SIGKILL at a random
# moment (0.3-2 s into each cycle, usually mid-render and often mid-submission), then restarts it,
# CYCLES times. Passes when no job is lost (every job that got a 202 is still known after every
# restart and ends completed, and outputs finished before a kill still download bit-identical)
# and none runs twice (each submission has an Idempotency-Key and one cut off by the kill is sent
# again, so the daemon ends with one job per key; a job recorded completed is never run again, by
# its attempt count and its daemon logs). The CI version is server.hardening_crash (3 cycles).
#
# Usage: bench/crash_loop.sh [build-dir] [cycles] [seed]     (defaults: build 200 random)
# Renders are 8-16 pixels, direct light only (HARDENING_TINY=0: the CI test's 16-64 pixel ones).
# Takes about 2-4 s per cycle on 2 cores, plus the final drain of the queue. Prints one CRASH line
# with the figures; the seed it prints reproduces the kill moments.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
export HARDENING_CYCLES=${2:-200} HARDENING_TINY=${HARDENING_TINY:-1}
[ -n "${3:-}" ] && export HARDENING_SEED=$3
exec python3 tests/server/test_hardening.py --pbgid "$build/server/pbgid" --source . crash
