#!/usr/bin/env bash
# README command 1: install packages, build, run the main job on the built-in
# default (no downloads). Extra arguments go to `s2d densemap`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh --target s2d
"${BUILD_DIR:-build}/apps/s2d" densemap "$@"
