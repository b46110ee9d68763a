#!/usr/bin/env bash
# Builds the libFuzzer harnesses with clang in their own build folder and runs each one for a
# bounded time from the seed corpus; fails on any crash, leak, sanitizer report or timeout.
#
#   tests/fuzz/run_short.sh [seconds-per-target] [build-dir]     (defaults: 20, build-fuzz)
#
# Environment: PBGI_FUZZ_CXX (the clang++ to use), PBGI_FUZZ_JOBS (build parallelism, default 2),
# PBGI_FUZZ_TARGETS (a space-separated subset of "gltf settings cloud_file"), PBGI_FUZZ_CORPUS (a
# folder whose <target>/ subfolders keep the grown corpus between runs; default: a scratch folder
# in the build dir, emptied first). Exits 0 with a message, running nothing, when clang or its
# libFuzzer runtime is missing. <target>.dict beside this script is passed as -dict.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
seconds="${1:-20}"
build="${2:-$root/build-fuzz}"
jobs="${PBGI_FUZZ_JOBS:-2}"
targets="${PBGI_FUZZ_TARGETS:-gltf settings cloud_file}"

cxx="${PBGI_FUZZ_CXX:-$(command -v clang++ || command -v clang++-14 || true)}"
command -v "$cxx" >/dev/null 2>&1 || cxx=""
if [ -z "$cxx" ]; then
    echo "fuzz: SKIPPED, clang++ not found (deploy/install-deps.sh installs clang libclang-rt-14-dev)"
    exit 0
fi
probe="$(mktemp -d)"
trap 'rm -rf "$probe"' EXIT
printf '%s\n' '#include <cstdint>' '#include <cstddef>' \
    'extern "C" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }' >"$probe/p.cpp"
if ! "$cxx" -fsanitize=fuzzer,address,undefined "$probe/p.cpp" -o "$probe/p" 2>"$probe/err"; then
    echo "fuzz: SKIPPED, $cxx cannot link -fsanitize=fuzzer,address,undefined (install libclang-rt-14-dev):"
    head -3 "$probe/err"
    exit 0
fi

generator=()
command -v ninja >/dev/null && generator=(-G Ninja)
if [ ! -f "$build/CMakeCache.txt" ]; then
    cmake -S "$here" -B "$build" "${generator[@]}" -DCMAKE_CXX_COMPILER="$cxx" >/dev/null
fi
cmake --build "$build" -j "$jobs"

work="${PBGI_FUZZ_CORPUS:-$build/corpus}"
if [ -z "${PBGI_FUZZ_CORPUS:-}" ]; then rm -rf "$work"; fi
mkdir -p "$build/artifacts"
status=0
for t in $targets; do
    mkdir -p "$work/$t"
    log="$build/fuzz_$t.log"
    echo "fuzz: $t for ${seconds}s"
    dict=()
    [ -f "$here/$t.dict" ] && dict=(-dict="$here/$t.dict")
    # Seeds are read-only inputs (second folder); new inputs go to the working corpus (first).
    if "$build/fuzz_$t" -max_total_time="$seconds" -rss_limit_mb=2560 -timeout=25 \
        -print_final_stats=1 -artifact_prefix="$build/artifacts/${t}-" "${dict[@]}" \
        "$work/$t" "$here/corpus/$t" >"$log" 2>&1; then
        execs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")"
        rate="$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log")"
        cov="$(grep -E '^#[0-9]+.*(DONE|cov:)' "$log" | tail -1 | grep -oE 'cov: [0-9]+ ft: [0-9]+' || true)"
        echo "fuzz: $t ok: ${execs:-?} executions, ${rate:-?}/s, $cov"
    else
        status=1
        echo "fuzz: $t FAILED (log $log, inputs $build/artifacts/${t}-*):"
        grep -E 'ERROR|SUMMARY|runtime error|terminate|==[0-9]+==' "$log" | head -20 || tail -30 "$log"
    fi
done
exit $status
