#!/usr/bin/env bash
# ASan + UBSan build with clang-14 (into ${BUILD_DIR:-build-asan}, separate from
# build/), then:
#   1. the test suite under the sanitizers (ctest -R "${TESTS:-.}"; TESTS=none skips it),
#   2. every libFuzzer harness (tests/fuzz) for ${FUZZ_SECONDS:-60} s each, starting
#      from its replay corpus; new crashing inputs land in $BUILD_DIR/fuzz-findings/.
# SCOPE=fuzz builds only s2d_core and the harnesses (minutes, not the whole
# tree with LibTorch code) and runs only the replay tests; SCOPE=core adds
# core_tests (the readers) to that. SCOPE=tsan is ThreadSanitizer instead, for
# the one multi-threaded library class: DenseMapper's tests (concurrent
# AddKeyframe, UpdatePoses and snapshots) built with -fsanitize=thread against
# the Release libraries of ${TSAN_BUILD:-build} (tests/mapping/tsan_dense_mapper.sh;
# ASan and TSan cannot share a build). Exit status: non-zero when a
# test fails or a harness finds a crash. Needs: clang-14, libfuzzer-14-dev
# (apt). Takes the build lock like scripts/build.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build-asan}
FUZZ_SECONDS=${FUZZ_SECONDS:-60}
TESTS=${TESTS:-.}
SCOPE=${SCOPE:-all}
JOBS=${JOBS:-2}
if [ "$SCOPE" = tsan ]; then
  [ -f "${TSAN_BUILD:-build}/mapping/libs2d_mapping.so" ] || bash scripts/build.sh --target s2d_mapping
  exec bash tests/mapping/tsan_dense_mapper.sh "${TSAN_BUILD:-build}"
fi
command -v clang++-14 >/dev/null || { echo "sanitize.sh: needs clang-14 (apt-get install clang-14 libfuzzer-14-dev)"; exit 2; }

flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g -O2"
exec 9>/tmp/s2d-build.lock
flock 9
if [ ! -f "$BUILD_DIR/build.ninja" ]; then
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 -DS2D_FUZZ=ON -DS2D_TEST_TIMEOUT=3600 \
    -DCMAKE_C_FLAGS="$flags" -DCMAKE_CXX_FLAGS="$flags -fsanitize=fuzzer-no-link" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
    -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" >"$BUILD_DIR.cmake.log" 2>&1 ||
    { cat "$BUILD_DIR.cmake.log"; exit 1; }
fi
harnesses=$(sed -n 's/^set(S2D_FUZZ_HARNESSES \(.*\))$/\1/p' tests/fuzz/CMakeLists.txt)
if [ "$SCOPE" = fuzz ] || [ "$SCOPE" = core ]; then
  targets=""
  for h in $harnesses; do targets="$targets s2d_fuzz_$h s2d_fuzz_replay_$h"; done
  if [ "$SCOPE" = core ]; then
    targets="$targets core_tests"
    TESTS=${TESTS_CORE:-"^fuzz_replay|^(AlignUmeyama|AssociateByTimestamp|AtomicWriteLeftovers|ColorDepth|DepthImages|DepthMetrics|Detection|EvaluateTrajectory|FrameLayout|FrameSize|ImageHeaders|ImagePairs|Intrinsics|Kitti|Matrix4x4File|NyuH5|NyuH5Limits|NyuRaw|PinholeCamera|ThreadCount|Tum|TumTrajectory|Velodyne)\."}
  else
    TESTS=${TESTS_FUZZ:-fuzz_replay}
  fi
  cmake --build "$BUILD_DIR" -j "$JOBS" --target $targets
else
  cmake --build "$BUILD_DIR" -j "$JOBS"
fi
flock -u 9

# LibTorch, OpenCV and HDF5 are not instrumented: container-overflow checks
# across that boundary give false reports.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=0:detect_container_overflow=0:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
status=0
if [ "$TESTS" != none ]; then
  # install.*: its outside consumer is built without the sanitizers and cannot
  # link against the sanitized libraries. Densemap.DefaultRunMatchesTheReadmeTable:
  # the README's 300-frame demo needs over an hour under ASan; the same pipeline
  # (VO, CNN, fusion, PLY) runs in the shorter Densemap tests.
  (cd "$BUILD_DIR" && ctest -R "$TESTS" -E "^install\\.|^Densemap\\.DefaultRunMatchesTheReadmeTable$" \
    -j "$JOBS" --output-on-failure --timeout 1800) || status=1
fi

findings="$BUILD_DIR/fuzz-findings"
mkdir -p "$findings"
for h in $harnesses; do
  bin="$BUILD_DIR/tests/fuzz/s2d_fuzz_$h"
  [ -x "$bin" ] || { echo "sanitize.sh: $bin was not built"; status=1; continue; }
  work="$BUILD_DIR/fuzz-corpus/$h"
  mkdir -p "$work" "$findings/$h"
  # Seeds: the files the replay tests run (written by tests/fuzz/CMakeLists.txt).
  while read -r seed; do
    if [ -f "$seed" ]; then cp -n "$seed" "$work/"; fi
  done <"$BUILD_DIR/tests/fuzz/seeds_$h.txt"
  # libFuzzer cuts seeds to max_len (default 1 MB): keep the largest whole.
  max_len=$(find "$work" -type f -printf '%s\n' | sort -n | tail -1)
  max_len=$(( ${max_len:-4096} > 4096 ? ${max_len:-4096} : 4096 ))
  echo "== fuzzing $h for ${FUZZ_SECONDS} s"
  if ! "$bin" -max_total_time="$FUZZ_SECONDS" -max_len="$max_len" -rss_limit_mb=4096 -timeout=20 \
      -artifact_prefix="$findings/$h/" -print_final_stats=1 "$work" >"$findings/$h.log" 2>&1; then
    echo "sanitize.sh: harness $h found a crash; see $findings/$h.log and $findings/$h/"
    tail -30 "$findings/$h.log"
    status=1
  fi
  grep -E "stat::number_of_executed_units|cov:" "$findings/$h.log" | tail -2 || true
done
exit $status
