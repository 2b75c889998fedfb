#!/usr/bin/env bash
# Configures and builds modslam. Usage: bringup/build.sh [release|debug|asan|tsan] [cmake --build args...]
# The build tree is build/<preset>; targets default to everything.
set -euo pipefail
cd "$(dirname "$0")/.."
preset=${1:-release}
shift || true
case "$preset" in
  release) type=Release; sanitizer="" ;;
  debug) type=Debug; sanitizer="" ;;
  asan) type=RelWithDebInfo; sanitizer=address ;;
  tsan) type=RelWithDebInfo; sanitizer=thread ;;
  *) echo "build.sh: unknown build '$preset' (release, debug, asan, tsan)" >&2; exit 2 ;;
esac
bench=ON
[ -z "$sanitizer" ] || bench=OFF
generator=()
command -v ninja >/dev/null && generator=(-G Ninja)
if [ ! -f "build/$preset/CMakeCache.txt" ]; then
  cmake -S . -B "build/$preset" "${generator[@]}" -DCMAKE_BUILD_TYPE=$type -DMODSLAM_SANITIZER=$sanitizer \
    -DMODSLAM_BUILD_BENCH=$bench
fi
cmake --build "build/$preset" -j"$(nproc)" "$@"
