#!/usr/bin/env bash
# Keeps the long fuzz runs' corpora in the repository, so the next run of bench/fuzz_cpu.sh goes
# on from the coverage already reached instead of from the seeds (build-fuzz/ does not survive a
# fresh machine; one session's grown corpus was lost that way).
#
#   bench/fuzz_corpus.sh save      minimise build-fuzz/corpus-long/<target>/ with libFuzzer's
#                                  -merge=1 (only inputs that add coverage are kept) and pack it
#                                  into tests/fuzz/corpus-long/<target>.tar.xz
#   bench/fuzz_corpus.sh restore   unpack those archives into build-fuzz/corpus-long/<target>/
#                                  (files already there are kept); fuzz_cpu.sh does this itself
#
# Needs the harnesses built (bench/fuzz_cpu.sh builds them). PBGI_FUZZ_TARGETS picks a subset.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build-fuzz"
corpus="${PBGI_FUZZ_CORPUS:-$build/corpus-long}"
store="$root/tests/fuzz/corpus-long"
targets="${PBGI_FUZZ_TARGETS:-gltf settings cloud_file}"

case "${1:-}" in
save)
    mkdir -p "$store"
    for t in $targets; do
        [ -d "$corpus/$t" ] || { echo "fuzz_corpus: no $corpus/$t, skipped"; continue; }
        min="$(mktemp -d)"
        "$build/fuzz_$t" -merge=1 -rss_limit_mb=2560 -timeout=25 "$min" "$corpus/$t" \
            >"$build/fuzz_corpus_$t.log" 2>&1 ||
            { echo "fuzz_corpus: merge of $t failed, see $build/fuzz_corpus_$t.log"; exit 1; }
        tar -C "$min" -cJf "$store/$t.tar.xz.tmp" . && mv "$store/$t.tar.xz.tmp" "$store/$t.tar.xz"
        echo "fuzz_corpus: $t: $(find "$corpus/$t" -type f | wc -l) files -> $(find "$min" -type f |
            wc -l) after -merge=1, $(stat -c %s "$store/$t.tar.xz") bytes packed"
        rm -rf "$min"
    done ;;
restore)
    for t in $targets; do
        [ -f "$store/$t.tar.xz" ] || continue
        mkdir -p "$corpus/$t"
        tar -C "$corpus/$t" --skip-old-files -xJf "$store/$t.tar.xz"
        echo "fuzz_corpus: $t: $(find "$corpus/$t" -type f | wc -l) files in $corpus/$t"
    done ;;
*)
    sed -n '2,/^set -e/{/^#/p}' "$0"
    exit 2 ;;
esac
