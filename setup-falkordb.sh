#!/usr/bin/env bash
# Fetches a real FalkorDB (redis-server and the FalkorDB module) from its
# PyPI package `falkordb-bin`, for the shared-graph tests and benchmarks and
# for a lab that runs its memory on one server. Seconds; cached outside the
# clone, so a re-run only checks it.
#   Output: $TUTOR_FALKORDB_DIR (default $XDG_CACHE_HOME/tutor/falkordb, else
#   ~/.cache/tutor/falkordb)/bin/{redis-server,falkordb.so}.
set -euo pipefail
version=1.4.1
wheel=falkordb_bin-$version-cp311-cp311-manylinux_2_17_x86_64.whl
# SHA-256 of that wheel as PyPI serves it.
sha256=e52b29313542cf18e0463b1130c1f517ff7b594638ee2fe6eea2b6f8ccfd4b9d
dir="${TUTOR_FALKORDB_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/tutor/falkordb}"
if [ -x "$dir/bin/redis-server" ] && [ -f "$dir/bin/falkordb.so" ] && [ "$(cat "$dir/bin/VERSION" 2>/dev/null)" = "$version" ]; then
  echo "setup-falkordb: FalkorDB $version is in $dir/bin" >&2
  exit 0
fi
work="$dir/src"
rm -rf "$work" && mkdir -p "$work" "$dir/bin"
echo "setup-falkordb: downloading falkordb-bin $version from PyPI" >&2
# The wheel is the same whatever Python runs pip: ask for it by its tags.
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.11 \
  --implementation cp --abi cp311 --platform manylinux_2_17_x86_64 \
  -d "$work" "falkordb-bin==$version"
[ -f "$work/$wheel" ] || { echo "setup-falkordb: pip did not leave $work/$wheel" >&2; exit 1; }
got=$(sha256sum "$work/$wheel" | cut -d' ' -f1)
if [ "$got" != "$sha256" ]; then
  echo "setup-falkordb: $wheel has SHA-256 $got, expected $sha256" >&2; exit 1
fi
python3 -m zipfile -e "$work/$wheel" "$work/x"
cp "$work/x/falkordb_bin-$version.data/purelib/falkordb_bin/bin/redis-server" \
   "$work/x/falkordb_bin-$version.data/purelib/falkordb_bin/bin/falkordb.so" "$dir/bin/"
chmod +x "$dir/bin/redis-server" "$dir/bin/falkordb.so"
"$dir/bin/redis-server" --version >/dev/null
echo "$version" > "$dir/bin/VERSION"
rm -rf "$work"
echo "setup-falkordb: FalkorDB $version is in $dir/bin" >&2
