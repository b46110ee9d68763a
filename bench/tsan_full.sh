#!/usr/bin/env bash
# The whole `tsan` preset, core and daemon together: everything built with -fsanitize=thread,
# then every core unit and numeric test (pbgi_tests), the server unit tests, the daemon suite
# (tests/server) and the CLI tests, core rendering on 2 threads beside the daemon's own. The
# suite's timeouts and the daemon harness's waits grow by PBGI_TEST_TIME_SCALE (8 in this
# build, tests/CMakeLists.txt). Any ThreadSanitizer report fails the test it is in (the harness
# reads every daemon log; a Catch2 test exits 66). Too long for .ci/run on 2 cores (which runs
# the server unit tests and the five racing daemon tests): results in docs/reliability_runs.md.
#
#   bench/tsan_full.sh [ctest -j, default 2] [extra ctest arguments, e.g. -R '^server\.']
#
# Environment: PBGI_TSAN_NICE (default 10) for the tests, PBGI_TSAN_PARTS (below), PBGI_TSAN_LOG
# (default build-tsan/tsan_full.log, appended to). With ccache:
#   CCACHE_BASEDIR=/work CCACHE_DIR=/work/.ccache bench/tsan_full.sh
# Log: build-tsan/tsan_full.log; the tests' wall and CPU time at its end.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
jobs="${1:-2}"
shift || true
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache
                                          -DCMAKE_C_COMPILER_LAUNCHER=ccache)
cmake --preset tsan "${launcher[@]}" >/dev/null || exit 1
cmake --build --preset tsan -j "$jobs" --target pbgid pbgi pbgid_unit_tests pbgi_tests || exit 1

# halt_on_error=0: a report does not end the daemon, so one test's run shows every report; the
# harness fails the test on any. exitcode=66: a Catch2 binary with a report fails its test.
export TSAN_OPTIONS="halt_on_error=0 exitcode=66 second_deadlock_stack=1 suppressions=$root/tests/tsan.supp"
export PBGI_TEST_THREADS=2
log="${PBGI_TSAN_LOG:-$root/build-tsan/tsan_full.log}"
: >>"$log"
status=0
# Three parts: 1, the daemon side (server unit tests and tests/server, where the threads are);
# 2, core's cases that compare thread counts; 3, the rest of core's unit and numeric tests and
# the CLI's (hours under TSan on 2 cores: each numeric case is minutes). PBGI_TSAN_PARTS picks
# (default "1 2 3"). Not run: fuzz (its own clang ASan build), browser (Chromium), cluster
# (PostgreSQL nodes), install (cmake --install).
threads='thread|bit-identical'
core='^(fuzz|browser|cluster|install|server|server_unit)$'
for part in ${PBGI_TSAN_PARTS:-1 2 3}; do
    case "$part" in
        1) sel=(-L '^(server|server_unit)$') ;;
        2) sel=(-LE "$core" -R "$threads") ;;
        3) sel=(-LE "$core" -E "$threads") ;;
    esac
    echo "tsan_full: part $part, ctest ${sel[*]} ($(date -u +%H:%M:%S))" | tee -a "$log"
    /usr/bin/time -f "tsan_full: part $part: %e s wall, %U+%S s CPU (ctest and its children)" \
        nice -n "${PBGI_TSAN_NICE:-10}" ctest --test-dir build-tsan -j "$jobs" "${sel[@]}" \
        --output-on-failure "$@" 2>&1 | tee -a "$log"
    [ "${PIPESTATUS[0]}" -eq 0 ] || status=1
done
echo "tsan_full: ThreadSanitizer reports in the output:" \
    "$(grep -c 'WARNING: ThreadSanitizer' "$log")" | tee -a "$log"
exit "$status"
