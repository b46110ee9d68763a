#!/usr/bin/env bash
# `cmake --install BUILD --prefix P` into a temporary prefix, then the installed tree as a user
# gets it: P/bin/pbgi and P/bin/pbgid run from there (--version, a small render), the systemd
# unit points at P/bin/pbgid, and the user's guide is there with every doc it links.
#   tests/install/test_install.sh BUILD_DIR SOURCE_DIR VERSION
set -euo pipefail
build=$(realpath "$1") source=$(realpath "$2") version=$3
prefix=$(mktemp -d /tmp/pbgi-install-XXXXXX)
trap 'rm -rf "$prefix"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$prefix" > "$prefix/install.log" ||
    { cat "$prefix/install.log"; fail "cmake --install"; }

[ -x "$prefix/bin/pbgi" ] || fail "no $prefix/bin/pbgi"
[ -x "$prefix/bin/pbgid" ] || fail "no $prefix/bin/pbgid"
out=$("$prefix/bin/pbgi" --version)
[ "$out" = "$version" ] || fail "pbgi --version said '$out', want '$version'"
out=$("$prefix/bin/pbgid" --version)
[ "$out" = "$version" ] || fail "pbgid --version said '$out', want '$version'"
# The installed client renders on its own (no build tree on its library path).
(cd "$prefix" && env -u LD_LIBRARY_PATH ./bin/pbgi render "$source/examples/cornell.gltf" \
    -o "$prefix/c.png" --width 8 --height 8 --set surfel_count=500 --set bounces=0 -q) ||
    fail "the installed pbgi could not render"
[ "$(head -c 4 "$prefix/c.png" | od -An -c | tr -d ' ')" = "211PNG" ] || fail "no PNG written"

unit="$prefix/lib/systemd/system/pbgid.service"
[ -f "$unit" ] || fail "no $unit"
grep -qx "ExecStart=$prefix/bin/pbgid --data-dir \${STATE_DIRECTORY} --log-format json" "$unit" ||
    fail "the unit's ExecStart is not $prefix/bin/pbgid: $(grep ExecStart "$unit")"
grep -q "^Documentation=file://$prefix/share/doc/pbgi/README.md$" "$unit" ||
    fail "the unit's Documentation does not name the installed README"
! grep -v "^#" "$unit" | grep -q "/usr/local" || fail "the installed unit still names /usr/local"
# The unit differs from deploy/pbgid.service only in those paths.
diff <(sed "s|$prefix|/usr/local|g" "$unit") "$source/deploy/pbgid.service" > /dev/null ||
    fail "the installed unit differs from deploy/pbgid.service beyond its paths"

doc="$prefix/share/doc/pbgi"
cmp -s "$doc/README.md" "$source/README.md" || fail "README.md not installed"
cmp -s "$doc/api/openapi.yaml" "$source/api/openapi.yaml" || fail "api/openapi.yaml not installed"
links=0
for target in $(grep -o '](\(docs\|bench\)/[^)#]*' "$source/README.md" | sed 's/^](//' | sort -u); do
    [ -f "$doc/$target" ] || fail "README links $target, not installed under $doc"
    cmp -s "$doc/$target" "$source/$target" || fail "$doc/$target differs from the source"
    links=$((links + 1))
done
[ "$links" -ge 5 ] || fail "the README links only $links docs"
echo "installed into $prefix: pbgi and pbgid $version, the unit, README.md and the $links docs it links"
