#!/usr/bin/env bash
# Installs exactly the Debian 12 packages that pbgi's build, tests and tools need.
# Idempotent; run as root or through sudo.
set -euo pipefail

packages=(
    build-essential cmake ninja-build pkg-config git
    libembree-dev libtinygltf-dev libstb-dev libopenexr-dev
    libglm-dev libspdlog-dev libfmt-dev catch2 libtbb-dev libcli11-dev
    libcpp-httplib-dev nlohmann-json3-dev libsqlite3-dev
    curl python3 python3-yaml systemd clang libclang-rt-14-dev wrk
    libnanoflann-dev
)
packages+=(libboost-dev)  # Boost.Asio/Beast (header-only): pbgid's event-driven HTTP transport
# tests/browser: the dashboard in a real headless browser (CTest label browser); a font, since
# chromium only recommends one and its layout checks measure text.
packages+=(chromium chromium-driver python3-selenium fonts-dejavu-core)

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
