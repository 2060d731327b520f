#!/usr/bin/env bash
# VO benchmark table: `s2d vo --bench` (default config, first frame's depth only)
# on the real sequences and on synthetic rooms (seeds 1..5, rendered once into
# out/bench_vo/). Prints one markdown row per sequence, BA on the tracking thread.
# The loop rows: the same rooms for 700 frames, one orbit and more, so the
# camera comes back to where it started (loop closing). The plain rows: the
# same rooms with plain walls and ceiling (configs/experiments/synth_plain_walls.yaml),
# where only the furniture and the floor give features.
# Usage: bash scripts/bench_vo.sh [data_dir]   (data_dir: the sample data with
# kitchen_sequence/ and box_sequence/; default ../shared/data)
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${1:-../shared/data}
S2D=${S2D:-build/apps/s2d}
OUT=out/bench_vo
mkdir -p "$OUT"
sequences=()
for name in kitchen_sequence box_sequence; do
  [ -d "$DATA/$name" ] && sequences+=("$DATA/$name") || echo "[bench_vo] $DATA/$name not found, skipped" >&2
done
for seed in 1 2 3 4 5; do
  dir="$OUT/synth_seed$seed"
  [ -f "$dir/groundtruth.txt" ] || "$S2D" synth -o "$dir" --seed "$seed" >"$OUT/synth_seed$seed.synth.log" 2>&1
  sequences+=("$dir")
done
for seed in 1 2 3 4 5; do
  dir="$OUT/synth_loop_seed$seed"
  [ -f "$dir/groundtruth.txt" ] || "$S2D" synth -o "$dir" --seed "$seed" --frames 700 >"$OUT/synth_loop_seed$seed.synth.log" 2>&1
  sequences+=("$dir")
done
for seed in 1 2 3 4 5; do
  dir="$OUT/synth_plain_seed$seed"
  [ -f "$dir/groundtruth.txt" ] || "$S2D" synth -o "$dir" --seed "$seed" \
    --config configs/experiments/synth_plain_walls.yaml >"$OUT/synth_plain_seed$seed.synth.log" 2>&1
  sequences+=("$dir")
done
# kitchen_sequence's intrinsics file holds the depth camera's (585); its colour
# camera's focal length is unpublished (7-Scenes papers use 525), so kitchen is
# also run at 505-565 px: how robust the VO is to that error.
runs=()
for seq in "${sequences[@]}"; do
  runs+=("$seq|")
  if [ "$(basename "$seq")" = kitchen_sequence ]; then
    for f in 505 525 545 565; do runs+=("$seq|$f,$f,320,240"); done
  fi
done
header_done=0
for run in "${runs[@]}"; do
  seq=${run%%|*}
  camera=${run#*|}
  name=$(basename "$seq")
  args=()
  if [ -n "$camera" ]; then
    args=(--camera "$camera")
    name="$name --camera $camera"
  fi
  log="$OUT/${name// /_}.log"
  "$S2D" vo "$seq" --bench "${args[@]}" >"$log" 2>&1
  if [ $header_done -eq 0 ]; then
    grep -m1 '^| .* | ORB ms' "$log" | sed 's/^| [^|]* |/| sequence |/'
    grep -m1 '^|---' "$log"
    header_done=1
  fi
  grep -m1 '^| BA on tracking thread' "$log" | sed "s#^| BA on tracking thread |#| $name |#"
done
echo
echo "(command: bash scripts/bench_vo.sh $DATA; one run per sequence; logs in $OUT/)"
