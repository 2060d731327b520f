#!/usr/bin/env bash
# Prepares out/gpu/, a folder that trains on any machine with PyTorch (CUDA
# when it has one) and nothing of this repository: the stage-5 training pack,
# scripts/train_gpu.py, its model-file module and the shipped model to start
# from. docs/gpu_training.md says what is in the pack and what the script does.
# Usage: bash scripts/make_gpu_pack.sh [data_dir] [frames]
#   data_dir: the sample data (default ../shared/data); frames: frames in the
#   pack (default 600: about 26 MB).
# Then, on the GPU machine, inside the copied folder:
#   python3 train_gpu.py train stage5.pack -o run --minutes 8 --batch 32 --init s2d_rgbd_r18_upproj_synth.s2dm
# and back here: bash scripts/bench_densify.sh ../shared/data models/s2d_rgbd_r18_upproj_synth.s2dm run/model.s2dm
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${1:-../shared/data}
FRAMES=${2:-600}
S2D=${S2D:-build/apps/s2d}
OUT=out/gpu
mkdir -p "$OUT"
"$S2D" train --config configs/train_gpu_stage5.yaml --data-root "$DATA" \
  --pack "$OUT/stage5.pack" --pack-frames "$FRAMES" --pack-jpeg-quality 90 | tail -1
cp scripts/train_gpu.py scripts/s2d_model_file.py models/s2d_rgbd_r18_upproj_synth.s2dm "$OUT/"
python3=/usr/bin/python3
"$python3" "$OUT/train_gpu.py" inspect "$OUT/stage5.pack" --draws 3
du -sh "$OUT"
