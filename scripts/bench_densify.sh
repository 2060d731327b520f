#!/usr/bin/env bash
# Densify benchmark table (models/README.md): `s2d eval` of one or more models
# against the best classical fill, at 50, 200 and 500 samples, per sampler:
#   - kitchen_sequence frames 400-499, the real held-out set (training recipes
#     may use frames 0-349 of the same room: 50 frames of gap), as given and
#     with its depth registered to colour (the fit of
#     scripts/rgbd_edge_alignment.py; docs/datasets.md);
#   - the out-of-room real sets no recipe trains on (box_sequence, nyu_five,
#     iclnuim_five, single_frames);
#   - the synthetic hold-out (rooms 800000.., never trained on), and the same
#     rooms with plain walls and ceilings (synthetic:800000:48:1), where ORB
#     finds nothing on the walls.
# Every model and fill runs in the same `s2d eval` process on the same frames
# and samples, so the ratios are paired.
# Usage: bash scripts/bench_densify.sh [data_dir] [model ...]
#   data_dir: the sample data (default ../shared/data); models: default the shipped one.
#   SAMPLERS (default "uniform orb vo") and SETS (default all; names as in `sets`
#   below) pick the rows. HEADROOM=1 also runs s2d_bench_fill_pair on each row
#   (what an oracle blend of the fills could reach; models/README.md).
# Output: out/bench_densify/<set>_<sampler>/eval.md (and headroom.md) and a
# summary on stdout.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${1:-../shared/data}
shift || true
MODELS=("$@")
[ ${#MODELS[@]} -gt 0 ] || MODELS=(models/s2d_rgbd_r18_upproj_synth.s2dm)
S2D=${S2D:-build/apps/s2d}
FILL_PAIR=${FILL_PAIR:-build/densify/s2d_bench_fill_pair}
SAMPLERS=${SAMPLERS:-uniform orb vo}
OUT=${OUT:-out/bench_densify}
mkdir -p "$OUT"
model_args=()
for m in "${MODELS[@]}"; do model_args+=(--model "$m"); done
# name|dataset[|options of s2d eval that open it]
kitchen_registration="--camera 526.5,526.5,322,238 --register-depth 585,585,320,240,0.03,0,0"
sets=("kitchen_test|$DATA/kitchen_sequence[400:500]"
      "kitchen_test_registered|$DATA/kitchen_sequence[400:500]|$kitchen_registration"
      "box|$DATA/box_sequence"
      "nyu_five|$DATA/nyu_five" "iclnuim_five|$DATA/iclnuim_five"
      "single_frames|$DATA/single_frames" "synthetic_holdout|synthetic:800000:48"
      "synthetic_plain_holdout|synthetic:800000:48:1")
for entry in "${sets[@]}"; do
  IFS='|' read -r name dataset open_options <<<"$entry"
  [ -z "${SETS:-}" ] || [[ " $SETS " == *" $name "* ]] || continue
  read -r -a open_args <<<"$open_options"
  for sampler in $SAMPLERS; do
    dir="$OUT/${name}_$sampler"
    echo "[bench_densify] $name, sampler $sampler" >&2
    "$S2D" eval "${model_args[@]}" --method delaunay,bilateral --dataset "$dataset" "${open_args[@]}" \
      --samples 50,200,500 --sampler "$sampler" --panels 2 -o "$dir" >"$dir.log" 2>&1 ||
      { cat "$dir.log"; exit 1; }
    echo "## $name, --sampler $sampler"
    # The paired-ratio table of eval.md.
    sed -n '/^| method | samples | RMSE (m) \[95/,/^$/p' "$dir/eval.md"
    [ "${HEADROOM:-0}" = 1 ] || continue
    "$FILL_PAIR" --dataset "$dataset" "${open_args[@]}" --samples 50,200,500 --sampler "$sampler" \
      >"$dir/headroom.md" 2>"$dir/headroom.log" || { cat "$dir/headroom.log"; exit 1; }
    cat "$dir/headroom.md"
  done
done
