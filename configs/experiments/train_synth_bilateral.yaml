# Result: hold-out RMSE 0.218 m vs 0.219 m for the bilateral fill alone (models/README.md, "What was tried"): the network learns to leave its fill almost untouched.
# The depth channel holds the joint bilateral fill of the samples and the
# network predicts a correction to it (depth_prefill, predict_residual).
#   s2d train --config configs/experiments/train_synth_bilateral.yaml -o out-train/bilateral
extends: train_synth_paper.yaml
model:
  depth_prefill: bilateral
  predict_residual: true
