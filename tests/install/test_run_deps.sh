#!/usr/bin/env bash
# `deploy/install-deps.sh --run` lists exactly the Debian packages that own the shared libraries
# pbgi and pbgid load directly (their ELF NEEDED entries): none missing, none extra; and the
# default choice (build + test, what deploy/test.sh installs) holds the build choice.
#   tests/install/test_run_deps.sh SOURCE_DIR PBGI PBGID
set -euo pipefail
source=$(realpath "$1") pbgi=$2 pbgid=$3
fail() { echo "FAIL: $*" >&2; exit 1; }

listed=$(bash "$source/deploy/install-deps.sh" --run --print | sort -u)
# Each NEEDED library's path as ldd resolves it, and the path dpkg may know it by (merged /usr:
# /lib and /usr/lib are one folder, each package names one of them).
libs=()
for exe in "$pbgi" "$pbgid"; do
    for lib in $(objdump -p "$exe" | awk '$1 == "NEEDED" { print $2 }'); do
        path=$(ldd "$exe" | awk -v l="$lib" '$1 == l { print $3 }')
        [ -n "$path" ] && [ -e "$path" ] || fail "$exe: $lib not found by ldd"
        libs+=("$path")
    done
done
candidates=()
for path in "${libs[@]}"; do
    candidates+=("$path" "$(realpath "$path")" "${path#/usr}" "/usr${path#/usr}")
done
# One dpkg -S for all of them (it reads the whole package database each call).
owners=$(dpkg -S "${candidates[@]}" 2>/dev/null || true)
needed=$(
    for path in "${libs[@]}"; do
        pkg=""
        for c in "$path" "$(realpath "$path")" "${path#/usr}" "/usr${path#/usr}"; do
            pkg=$(echo "$owners" | awk -v c="$c" '$2 == c { sub(/:.*/, "", $1); print $1; exit }')
            [ -n "$pkg" ] && break
        done
        [ -n "$pkg" ] || fail "no package owns $path"
        echo "$pkg"
    done | sort -u
)
missing=$(comm -13 <(echo "$listed") <(echo "$needed"))
extra=$(comm -23 <(echo "$listed") <(echo "$needed"))
[ -z "$missing" ] || fail "install-deps.sh --run lacks: $missing"
[ -z "$extra" ] || fail "install-deps.sh --run lists packages neither binary loads: $extra"
all=$(bash "$source/deploy/install-deps.sh" --print | sort -u)
build=$(bash "$source/deploy/install-deps.sh" --build --print | sort -u)
[ -z "$(comm -13 <(echo "$all") <(echo "$build"))" ] || fail "the default choice lacks build packages"
for p in clang wrk systemd chromium; do
    ! echo "$build" | grep -qx "$p" || fail "--build lists $p, a test-only package"
    echo "$all" | grep -qx "$p" || fail "the default choice lacks $p"
done
echo "install-deps.sh --run: $(echo "$needed" | wc -l) packages, exactly those owning the NEEDED libraries of pbgi and pbgid"
