#!/usr/bin/env bash
# Configures and builds s2d into ${BUILD_DIR:-build} (Release, Ninja, ccache).
# Extra arguments go to `cmake --build` (e.g. --target s2d). Builds on this
# machine are serialised through a lock file: two at once only thrash 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
BUILD_TYPE=${BUILD_TYPE:-Release}
JOBS=${JOBS:-2}
exec 9>/tmp/s2d-build.lock
flock 9
if [ ! -f "$BUILD_DIR/build.ninja" ]; then
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE="$BUILD_TYPE" ${CMAKE_ARGS:-} >"$BUILD_DIR.cmake.log" 2>&1 ||
    { cat "$BUILD_DIR.cmake.log"; exit 1; }
fi
cmake --build "$BUILD_DIR" -j "$JOBS" "$@"
