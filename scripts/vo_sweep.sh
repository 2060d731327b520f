#!/usr/bin/env bash
# One row of VO accuracy for a config: kitchen_sequence at seven focal lengths
# (its colour camera's is unpublished; the file holds the depth camera's 585),
# box_sequence and the synthetic rooms of seeds 1-5 (rendered by
# scripts/bench_vo.sh into out/bench_vo/). Cells: Sim(3) ATE % of the path,
# with the lost frames in brackets when there are any. Two runs at a time.
# Usage: bash scripts/vo_sweep.sh [config.yaml] [data_dir]   (default: default config, ../shared/data)
set -euo pipefail
cd "$(dirname "$0")/.."
CONFIG=${1:-}
DATA=${2:-../shared/data}
S2D=${S2D:-build/apps/s2d}
OUT=out/vo_sweep/$(basename "${CONFIG:-default}" .yaml)
mkdir -p "$OUT"
for seed in 1 2 3 4 5; do
  [ -f "out/bench_vo/synth_seed$seed/groundtruth.txt" ] ||
    { echo "vo_sweep: out/bench_vo/synth_seed$seed missing: run scripts/bench_vo.sh once" >&2; exit 1; }
done
config_args=()
[ -n "$CONFIG" ] && config_args=(--config "$CONFIG")
names=() ; commands=()
for f in 505 525 545 565 575 585 595; do
  names+=("k$f")
  if [ $f = 585 ]; then commands+=("$DATA/kitchen_sequence"); else commands+=("$DATA/kitchen_sequence --camera $f,$f,320,240"); fi
done
names+=(box); commands+=("$DATA/box_sequence")
for seed in 1 2 3 4 5; do names+=("s$seed"); commands+=("out/bench_vo/synth_seed$seed"); done
for i in "${!names[@]}"; do
  # shellcheck disable=SC2086
  "$S2D" vo ${commands[$i]} "${config_args[@]}" >"$OUT/${names[$i]}.log" 2>&1 &
  [ "$(jobs -r | wc -l)" -ge 2 ] && wait -n
done
wait
row="| ${CONFIG:-default config} |"
for n in "${names[@]}"; do
  log="$OUT/$n.log"
  ate=$(grep -o '= [0-9.]* % of' "$log" | head -1 | cut -d' ' -f2)
  lost=$(grep -o 'lost [0-9]*' "$log" | head -1 | cut -d' ' -f2)
  cell=${ate:--}
  [ "${lost:-0}" != 0 ] && cell="$cell ($lost)"
  row="$row $cell |"
done
echo "| config | kitchen 505 | 525 | 545 | 565 | 575 | 585 (file) | 595 | box | seed 1 | 2 | 3 | 4 | 5 |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
echo "$row"
