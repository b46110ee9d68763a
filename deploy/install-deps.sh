#!/usr/bin/env bash
# Installs the Debian 12 packages pbgi needs. Idempotent; run as root or through sudo.
#   deploy/install-deps.sh           building and testing: everything (deploy/test.sh and CI)
#   deploy/install-deps.sh --build   building only: compilers, CMake and the -dev packages
#   deploy/install-deps.sh --run     running only: the shared libraries pbgi and pbgid load
# --print lists the packages of that choice instead of installing them.
set -euo pipefail

# What the built pbgi and pbgid load (their NEEDED libraries; apt brings what those load).
# tests/install/test_run_deps.sh checks this list against the binaries.
run=(
    libc6 libgcc-s1 libstdc++6 libembree3-3 libtbb12 libopenexr-3-1-30
    libspdlog1.10 libfmt9 libcpp-httplib0.11 libsqlite3-0 libssl3 zlib1g libstb0 libtinygltf2d
    libpqxx-6.4
)
# Compilers, CMake and the headers and libraries the build links.
build=(
    build-essential cmake ninja-build pkg-config git
    libembree-dev libtinygltf-dev libstb-dev libopenexr-dev
    libglm-dev libspdlog-dev libfmt-dev catch2 libtbb-dev libcli11-dev
    libcpp-httplib-dev nlohmann-json3-dev libsqlite3-dev libnanoflann-dev
    libpqxx-dev libpq-dev
    libboost-dev  # Boost.Asio and Beast, header-only: pbgid's event-driven HTTP transport
)
# The tests: curl and Python drive the daemon (python3-yaml reads the spec), systemd-analyze
# checks the unit, clang with its runtime builds the fuzzers, wrk loads /livez; tests/browser
# runs the dashboard in headless chromium (a font, since chromium only recommends one and its
# layout checks measure text); tests/cluster starts a real PostgreSQL 15 (issue 17).
test=(
    curl python3 python3-yaml systemd clang libclang-rt-14-dev wrk
    chromium chromium-driver python3-selenium fonts-dejavu-core
    postgresql-15
)

choice=all print=0
for arg in "$@"; do
    case "$arg" in
        --run) choice=run ;;
        --build) choice=build ;;
        --print) print=1 ;;
        *) echo "usage: $0 [--run | --build] [--print]" >&2; exit 2 ;;
    esac
done
case "$choice" in
    run) packages=("${run[@]}") ;;
    build) packages=("${build[@]}") ;;
    all) packages=("${build[@]}" "${test[@]}") ;;
esac
if [ "$print" -eq 1 ]; then
    printf '%s\n' "${packages[@]}"
    exit 0
fi

if [ "$(id -u)" -eq 0 ]; then sudo=""; else sudo="sudo"; fi

missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
    echo "install-deps: all ${#packages[@]} packages already installed"
    exit 0
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -q
$sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
