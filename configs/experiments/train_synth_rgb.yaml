# Result: hold-out RMSE 0.722 m vs 0.186 m for stage 1 with its samples (models/README.md, "RGB-only twin"): RGBd is 0.26x RGB-only.
# RGB-only twin of stage 1 of the shipped model (the paper's RGB vs RGBd
# comparison): same network with decoder skips, data, schedule and seeds; no
# sparse depth, so no fills and no gate.
#   s2d train --config configs/experiments/train_synth_rgb.yaml -o out-train/rgb
extends: ../train_shipped_stage1_pair.yaml
model:
  modality: rgb
  depth_prefill: none
  predict_residual: false
