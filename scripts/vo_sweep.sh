#!/usr/bin/env bash
# One row of VO accuracy for a config: kitchen_sequence at seven focal lengths
# (its colour camera's is unpublished; the file holds the depth camera's 585),
# box_sequence, the synthetic rooms of seeds 1-5 and the same rooms with plain
# walls (p1-p5; all rendered by scripts/bench_vo.sh into out/bench_vo/). Cells: Sim(3) ATE % of the path,
# with the lost frames in brackets when there are any; a second row has the
# median over the seeds of the map's depth-scale spread. Two runs at a time.
# SEEDS="0 1 2 3" runs every cell once per RANSAC seed (random_seed appended to
# the config, which must not set it) and prints the median and the range: the
# VO's outcome on a hard stretch depends on its samples, and one run hides that.
# Usage: [SEEDS="0 1 2 3"] [SUMMARY_ONLY=1] bash scripts/vo_sweep.sh [config.yaml] [data_dir]
#        (default: default config, seed 0, ../shared/data)
set -euo pipefail
cd "$(dirname "$0")/.."
CONFIG=${1:-}
DATA=${2:-../shared/data}
S2D=${S2D:-build/apps/s2d}
SEEDS=${SEEDS:-0}
OUT=out/vo_sweep/$(basename "${CONFIG:-default}" .yaml)
mkdir -p "$OUT"
for seed in 1 2 3 4 5; do
  for room in synth_seed$seed synth_plain_seed$seed; do
    [ -f "out/bench_vo/$room/groundtruth.txt" ] ||
      { echo "vo_sweep: out/bench_vo/$room missing: run scripts/bench_vo.sh once" >&2; exit 1; }
  done
done
names=() ; commands=()
for f in 505 525 545 565 575 585 595; do
  names+=("k$f")
  if [ $f = 585 ]; then commands+=("$DATA/kitchen_sequence"); else commands+=("$DATA/kitchen_sequence --camera $f,$f,320,240"); fi
done
names+=(box); commands+=("$DATA/box_sequence")
for seed in 1 2 3 4 5; do names+=("s$seed"); commands+=("out/bench_vo/synth_seed$seed"); done
for seed in 1 2 3 4 5; do names+=("p$seed"); commands+=("out/bench_vo/synth_plain_seed$seed"); done
for r in $SEEDS; do
  [ -n "${SUMMARY_ONLY:-}" ] && break  # SUMMARY_ONLY=1: the table from the logs already in $OUT
  config="$OUT/config_seed$r.yaml"
  { [ -n "$CONFIG" ] && cat "$CONFIG"; echo; echo "random_seed: $r"; } >"$config"
  for i in "${!names[@]}"; do
    # shellcheck disable=SC2086
    "$S2D" vo ${commands[$i]} --config "$config" >"$OUT/${names[$i]}_seed$r.log" 2>&1 &
    [ "$(jobs -r | wc -l)" -ge 2 ] && wait -n
  done
done
wait
# Reads "value:lost" lines (value nan: no log) and prints their median, with
# the range when there are several and range is 1, and the lost frames summed
# when any; "-" when there is no value.
summarise() {
  sort -t: -k1,1g | awk -F: -v range="$1" '
    $1 == "nan" || $1 == "" { next }
    { a[++n] = $1; lost += $2 }
    END {
      if (n == 0) { print "-"; exit }
      m = (n % 2) ? a[(n + 1) / 2] : (a[n / 2] + a[n / 2 + 1]) / 2
      cell = (n == 1 || !range) ? sprintf("%.2f", m) : sprintf("%.2f [%.2f-%.2f]", m, a[1], a[n])
      if (lost > 0) cell = cell " (" lost ")"
      print cell
    }'
}
row="| ${CONFIG:-default config} |"
spread_row="| ${CONFIG:-default config}, depth-scale spread % |"
for n in "${names[@]}"; do
  cells=""
  spreads=""
  for r in $SEEDS; do
    log="$OUT/${n}_seed$r.log"
    [ -f "$log" ] || { cells="$cells nan:0"; continue; }  # a sweep from before this cell existed
    ate=$(grep -o '= [0-9.]* % of' "$log" | head -1 | cut -d' ' -f2)
    # The summary line; the progress lines also say "lost" (a frame's status).
    lost=$(grep -m1 '^frames ' "$log" | grep -o 'lost [0-9]*' | cut -d' ' -f2)
    cells="$cells ${ate:-nan}:${lost:-0}"
    # The map's depth-scale spread (RGB-D sequences with two or more 100-frame windows).
    line=$(grep 'per 100 frames: .* spread' "$log" | tail -1 || true)
    if [ "$(echo "$line" | sed 's/.*frames: //; s/ ->.*//' | wc -w)" -ge 2 ]; then
      spreads="$spreads $(echo "$line" | grep -o 'spread [0-9.]*' | cut -d' ' -f2):0"
    fi
  done
  # One seed: "ATE (lost)"; several: "median [min-max] (lost frames, summed)".
  row="$row $(echo $cells | tr ' ' '\n' | summarise 1) |"
  spread_row="$spread_row $(echo $spreads | tr ' ' '\n' | summarise 0) |"
done
echo "| config | kitchen 505 | 525 | 545 | 565 | 575 | 585 (file) | 595 | box | seed 1 | 2 | 3 | 4 | 5 | plain 1 | 2 | 3 | 4 | 5 |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
echo "$row"
echo "$spread_row"
