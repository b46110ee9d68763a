#!/usr/bin/env bash
# Quick start: installs the dependencies, builds Release, starts pbgid with a fresh data folder,
# renders the bundled Cornell box through its HTTP API with curl, and says where the image is.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)"

data=$(mktemp -d -t pbgid-quickstart.XXXXXX)
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
build/server/pbgid --listen "127.0.0.1:$port" --data-dir "$data" >"$data/pbgid.log" 2>&1 &
pid=$!
trap 'kill $pid 2>/dev/null; wait $pid 2>/dev/null || true' EXIT
for _ in $(seq 1 100); do
    curl -fs "http://127.0.0.1:$port/readyz" >/dev/null 2>&1 && break
    sleep 0.1
done

out="$PWD/cornell.png"
curl -fsS --data-binary @examples/cornell.gltf -H 'Content-Type: model/gltf+json' \
    -D "$data/headers.txt" -o "$out" \
    "http://127.0.0.1:$port/v1/render?width=256&height=256&format=png&bounces=1"
echo "pbgid rendered examples/cornell.gltf (job $(grep -i '^x-pbgi-job' "$data/headers.txt" | tr -d '\r' | cut -d' ' -f2))"
echo "wrote $out"
