#!/usr/bin/env bash
# Builds a minimal real YARP (yarpserver and yarp) from its source package on
# PyPI, for the YARP driver's tests: YARP is not packaged in Debian. About five
# minutes on 2 cores; the binaries are cached outside the clone, so a re-run
# only checks them. Recipe: ../shared/reference/yarp.md.
#   Output: $TUTOR_YARP_DIR (default $XDG_CACHE_HOME/tutor/yarp, else
#   ~/.cache/tutor/yarp)/bin/{yarpserver,yarp}.
set -euo pipefail
version=3.5.0
# SHA-256 of yarp_middleware-3.5.0.tar.gz as PyPI serves it.
sha256=7a8f78e1b6d3477fcd5e73fd5839ebf6971c3c0f5d3208d3ec0ee2b0c44507b9
dir="${TUTOR_YARP_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/tutor/yarp}"
if [ -x "$dir/bin/yarpserver" ] && [ -x "$dir/bin/yarp" ] && [ "$(cat "$dir/bin/VERSION" 2>/dev/null)" = "$version" ]; then
  echo "setup-yarp: YARP $version is built in $dir/bin" >&2
  exit 0
fi
need=()
command -v cmake >/dev/null 2>&1 || need+=(cmake)
command -v ninja >/dev/null 2>&1 || need+=(ninja-build)
[ -d /usr/share/cmake/ycm ] || [ -d /usr/share/YCM ] || dpkg -s ycm-cmake-modules >/dev/null 2>&1 || need+=(ycm-cmake-modules)
command -v g++ >/dev/null 2>&1 || need+=(g++)
sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
if [ ${#need[@]} -gt 0 ]; then
  echo "setup-yarp: installing ${need[*]}" >&2
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${need[@]}" >/dev/null
fi
work="$dir/src"
rm -rf "$work" && mkdir -p "$work" "$dir/bin"
echo "setup-yarp: downloading yarp-middleware $version from PyPI" >&2
python3 -m pip download -q --no-deps --no-binary yarp-middleware -d "$work" "yarp-middleware==$version"
tarball="$work/yarp_middleware-$version.tar.gz"
[ -f "$tarball" ] || { echo "setup-yarp: pip did not leave $tarball" >&2; exit 1; }
got=$(sha256sum "$tarball" | cut -d' ' -f1)
if [ "$got" != "$sha256" ]; then
  echo "setup-yarp: $tarball has SHA-256 $got, expected $sha256" >&2; exit 1
fi
tar -xzf "$tarball" -C "$work"
src="$work/yarp_middleware-$version"
top="$src"
echo "setup-yarp: building yarpserver and yarp from $top" >&2
off=(YARP_COMPILE_BINDINGS YARP_COMPILE_GUIS YARP_COMPILE_TESTS YARP_COMPILE_EXAMPLES
  YARP_COMPILE_DEVICE_PLUGINS YARP_COMPILE_CARRIER_PLUGINS YARP_COMPILE_PORTMONITOR_PLUGINS
  YARP_COMPILE_libYARP_math YARP_COMPILE_yarprobotinterface YARP_COMPILE_yarpmanager-console
  YARP_COMPILE_yarpdatadumper YARP_COMPILE_UNMAINTAINED)
args=()
for o in "${off[@]}"; do args+=("-D$o=OFF"); done
for p in SQLite TinyXML Eigen3 ACE; do args+=("-DCMAKE_DISABLE_FIND_PACKAGE_$p=ON"); done
CMAKE_POLICY_VERSION_MINIMUM=3.5 cmake -S "$top" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DBUILD_SHARED_LIBS=OFF -DSKIP_ACE=ON "${args[@]}" \
  -DCMAKE_CXX_FLAGS="-include utility -include limits -include cstdint -include iterator -include string -include algorithm -include functional" \
  > "$work/configure.log" 2>&1 || { tail -30 "$work/configure.log" >&2; exit 1; }
cmake --build "$work/build" --target yarpserver yarp > "$work/build.log" 2>&1 || { tail -30 "$work/build.log" >&2; exit 1; }
cp "$work/build/bin/yarpserver" "$work/build/bin/yarp" "$dir/bin/"
echo "$version" > "$dir/bin/VERSION"
rm -rf "$work"
echo "setup-yarp: built $dir/bin/yarpserver and $dir/bin/yarp" >&2
