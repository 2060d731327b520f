#!/usr/bin/env bash
# Installs the build tree into a temporary prefix and builds + runs an outside
# project against it with find_package(s2d). Args: <build dir> <consumer source dir>.
set -euo pipefail
BUILD=$1
CONSUMER=$2
WORK=$(mktemp -d "${TMPDIR:-/tmp}/s2d_install_test.XXXXXX")
trap 'rm -rf "$WORK"' EXIT
cmake --install "$BUILD" --prefix "$WORK/prefix" >"$WORK/install.log" || { cat "$WORK/install.log"; exit 1; }
test -f "$WORK/prefix/include/s2d/mapping/dense_map.h"
test -f "$WORK/prefix/include/s2d/mapping/dense_mapper.h"
test -f "$WORK/prefix/lib/cmake/s2d/s2dConfig.cmake" || test -f "$WORK/prefix/lib/x86_64-linux-gnu/cmake/s2d/s2dConfig.cmake"
# No heavy dependency may leak into a public header.
if grep -rlE '#include <(pcl|torch|ceres|opengv)/' "$WORK/prefix/include/s2d"; then
  echo "a public header includes PCL / LibTorch / Ceres / OpenGV"; exit 1
fi
# The installed command finds its shipped model and configs beside itself,
# from any working directory, without the source tree's help.
MODEL="$WORK/prefix/share/s2d/models/s2d_rgbd_r18_upproj_synth.s2dm"
test -f "$MODEL"
test -f "$WORK/prefix/share/s2d/configs/densemap.yaml"
(cd "$WORK" && "$WORK/prefix/bin/s2d" synth -o seq --frames 1 >synth.log 2>&1) || { cat "$WORK/synth.log"; exit 1; }
(cd "$WORK" && "$WORK/prefix/bin/s2d" densify --rgb seq/rgb/0.000000.png --depth seq/depth/0.000000.png \
  --depth-scale 5000 --samples 200 -o dense.png >densify.log 2>&1) || { cat "$WORK/densify.log"; exit 1; }
grep -qF "$MODEL" "$WORK/densify.log" || { echo "s2d densify did not use the installed model:"; cat "$WORK/densify.log"; exit 1; }
test -s "$WORK/dense.png"
GEN=()
command -v ninja >/dev/null && GEN=(-G Ninja)
cmake -S "$CONSUMER" -B "$WORK/build" "${GEN[@]}" -DCMAKE_PREFIX_PATH="$WORK/prefix" \
  -DCMAKE_BUILD_TYPE=Release >"$WORK/configure.log" || { cat "$WORK/configure.log"; exit 1; }
cmake --build "$WORK/build" >"$WORK/build.log" 2>&1 || { cat "$WORK/build.log"; exit 1; }
"$WORK/build/consumer" "$WORK/map.ply"
test -s "$WORK/map.ply"
"$WORK/build/embed_example" "$WORK/dense_map"
test -s "$WORK/dense_map/map.ply" && test -s "$WORK/dense_map/map_views.png" && test -s "$WORK/dense_map/manifest.txt"
# docs/embedding.md shows embed_example.cc verbatim (between its marker lines).
DOC="$CONSUMER/../../../docs/embedding.md"
if [ -f "$DOC" ]; then
  sed -n '/^<!-- begin tests\/install\/consumer\/embed_example.cc -->$/,/^<!-- end -->$/p' "$DOC" |
    sed '1,2d;$d' | sed '$d' >"$WORK/doc_example.cc"
  diff -u "$CONSUMER/embed_example.cc" "$WORK/doc_example.cc" ||
    { echo "docs/embedding.md differs from tests/install/consumer/embed_example.cc"; exit 1; }
fi
echo "install test: OK"
