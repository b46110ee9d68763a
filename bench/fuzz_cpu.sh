#!/usr/bin/env bash
# Runs every libFuzzer harness of tests/fuzz at the same time under `nice -n 19` and stops each
# one when its own CPU time (user + sys of the fuzzer process, /proc/PID/stat) reaches the budget,
# or all of them at a wall-clock deadline, whichever comes first. libFuzzer's -max_total_time is
# wall time, which on a loaded machine buys a few minutes of CPU, not the hour asked for.
# Stopping is SIGUSR1 (libFuzzer's graceful exit: it finishes the input and prints its stats).
# A target that crashes is restarted on its grown corpus (the crash input stays in artifacts/),
# its CPU carried over, so one crash does not end the run.
#
#   bench/fuzz_cpu.sh [cpu-seconds-per-target] [deadline]    defaults: 3600, none
#   e.g. bench/fuzz_cpu.sh 3600 '20:55 UTC'
#
# Corpus: build-fuzz/corpus-long/<target>/ (kept between runs), first filled from the archives in
# tests/fuzz/corpus-long/ that `bench/fuzz_corpus.sh save` wrote after the last long run, so a
# fresh machine goes on from the coverage reached; logs build-fuzz/fuzz_cpu_<t>.log; crashes
# build-fuzz/artifacts/; summary table build-fuzz/fuzz_cpu_summary.txt (also printed).
# PBGI_FUZZ_TARGETS picks a subset of "gltf settings cloud_file". Needs what tests/fuzz needs.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
budget="${1:-3600}"
deadline=0
[ -n "${2:-}" ] && deadline="$(date -d "$2" +%s)"
build="$root/build-fuzz"
corpus="${PBGI_FUZZ_CORPUS:-$build/corpus-long}"
targets="${PBGI_FUZZ_TARGETS:-gltf settings cloud_file}"
tick="$(getconf CLK_TCK)"

if [ ! -f "$build/CMakeCache.txt" ]; then
    cmake -S "$root/tests/fuzz" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER="$(command -v clang++)"
fi
cmake --build "$build" -j "${PBGI_FUZZ_JOBS:-2}"
mkdir -p "$build/artifacts"
PBGI_FUZZ_CORPUS="$corpus" PBGI_FUZZ_TARGETS="$targets" "$root/bench/fuzz_corpus.sh" restore

declare -A pid done_cpu start runs
cpu_of() {  # user+sys seconds of a live process (fields 14, 15 after the ")" of the name)
    local stat
    stat="$(cat "/proc/$1/stat" 2>/dev/null)" || { echo -1; return; }
    stat="${stat##*) }"
    read -r -a f <<<"$stat"
    echo $(((f[11] + f[12]) / tick))
}
launch() {  # $1 target; appends to its log
    local t="$1" dict=()
    [ -f "$root/tests/fuzz/$t.dict" ] && dict=(-dict="$root/tests/fuzz/$t.dict")
    mkdir -p "$corpus/$t"
    nice -n 19 "$build/fuzz_$t" -rss_limit_mb=2560 -timeout=25 -print_final_stats=1 \
        -artifact_prefix="$build/artifacts/${t}-" "${dict[@]}" "$corpus/$t" \
        "$root/tests/fuzz/corpus/$t" >>"$build/fuzz_cpu_$t.log" 2>&1 &
    pid[$t]=$!
    runs[$t]=$((${runs[$t]:-0} + 1))
}
for t in $targets; do
    : >"$build/fuzz_cpu_$t.log"
    done_cpu[$t]=0
    start[$t]="$(date +%s)"
    launch "$t"
done

declare -A cpu last stopped
while :; do
    live=0
    for t in $targets; do
        [ -n "${stopped[$t]:-}" ] && continue
        c="$(cpu_of "${pid[$t]}")"
        if [ "$c" -ge 0 ] && kill -0 "${pid[$t]}" 2>/dev/null; then
            last[$t]="$c"
            cpu[$t]=$((done_cpu[$t] + c))
            if [ "${cpu[$t]}" -ge "$budget" ] || { [ "$deadline" -gt 0 ] && [ "$(date +%s)" -ge "$deadline" ]; }; then
                kill -USR1 "${pid[$t]}"
                wait "${pid[$t]}" || true
                stopped[$t]="$(date +%s)"
            else
                live=1
            fi
        else  # exited on its own: a crash or a sanitizer report; keep going on the grown corpus
            wait "${pid[$t]}" || true
            done_cpu[$t]=$((done_cpu[$t] + ${last[$t]:-0}))
            last[$t]=0
            echo "fuzz_cpu: $t exited at ${done_cpu[$t]} CPU s (see $build/fuzz_cpu_$t.log), restarting"
            launch "$t"
            live=1
        fi
    done
    [ "$live" -eq 0 ] && break
    sleep 5
done

summary="$build/fuzz_cpu_summary.txt"
{
    printf '%-11s %8s %8s %6s %12s %7s %7s %14s %7s\n' target cpu_s wall_s starts execs cov ft corpus crashes
    for t in $targets; do
        log="$build/fuzz_cpu_$t.log"
        execs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | paste -sd+ | bc)"
        line="$(grep -E '^#[0-9]+' "$log" | tail -1)"
        cov="$(sed -nE 's/.* cov: ([0-9]+).*/\1/p' <<<"$line")"
        ft="$(sed -nE 's/.* ft: ([0-9]+).*/\1/p' <<<"$line")"
        corp="$(sed -nE 's/.* corp: ([0-9]+\/[0-9]+[a-zA-Z]+).*/\1/p' <<<"$line")"
        crashes="$(find "$build/artifacts" -name "${t}-*" | wc -l)"
        printf '%-11s %8s %8s %6s %12s %7s %7s %14s %7s\n' "$t" "${cpu[$t]:-0}" \
            $((stopped[$t] - start[$t])) "${runs[$t]}" "${execs:-?}" "${cov:-?}" "${ft:-?}" \
            "${corp:-?}" "$crashes"
    done
    echo "corpus folders (files, bytes; include inputs libFuzzer later replaced by smaller ones):"
    for t in $targets; do
        echo "  $t: $(find "$corpus/$t" -type f | wc -l) files, $(du -sb "$corpus/$t" | cut -f1) bytes"
    done
} | tee "$summary"
echo "keep the grown corpus for the next run: bench/fuzz_corpus.sh save, then commit tests/fuzz/corpus-long/"
