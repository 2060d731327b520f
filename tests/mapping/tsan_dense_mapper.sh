#!/usr/bin/env bash
# ThreadSanitizer check of DenseMapper's locking (a manual check, ~1 min on 2
# cores): dense_mapper.cc and its test are built with -fsanitize=thread and
# linked against the Release libraries of <build dir> (default build/), whose
# own copies of the DenseMapper symbols the executable's instrumented ones
# override. DenseMap, the densifiers and LibTorch stay uninstrumented: the check
# covers the queue, the worker hand-off, the statistics and the map lock.
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=$(realpath "${1:-build}")
[ $# -gt 0 ] && shift
OUT=$(mktemp -d "${TMPDIR:-/tmp}/s2d_tsan.XXXXXX")
trap 'rm -rf "$OUT"' EXIT
g++ -std=c++17 -O1 -g -fsanitize=thread -fPIE -pie -pthread \
  -DS2D_SHARED_DATA_DIR="\"$PWD/../shared/data\"" -DS2D_SOURCE_DIR="\"$PWD\"" \
  -Icore/include -Idensify/include -Imapping/include -Itests -Itests/mapping \
  -isystem /usr/include/eigen3 -isystem /usr/include/opencv4 \
  tests/mapping/dense_mapper_test.cc mapping/src/dense_mapper.cc tests/testing/testing.cc \
  -o "$OUT/dense_mapper_tests_tsan" \
  -L"$BUILD/core" -L"$BUILD/densify" -L"$BUILD/mapping" \
  -Wl,-rpath,"$BUILD/core:$BUILD/densify:$BUILD/mapping" \
  -ls2d_mapping -ls2d_densify -ls2d_core -lgtest_main -lgtest -lopencv_core -lopencv_imgproc -lopencv_imgcodecs
TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$PWD/tests/mapping/tsan.supp" "$OUT/dense_mapper_tests_tsan" "$@"
echo "tsan: DenseMapper tests clean"
