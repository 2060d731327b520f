# Result: hold-out RMSE 0.217 m vs 0.218 m without skips and 0.219 m for the bilateral fill (models/README.md, "What was tried"): not worth a new model file.
# train_synth_bilateral.yaml plus decoder skip connections (model.decoder_skips),
# a larger pool (250 rooms x 24 views) and 3 epochs of 450 iterations.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_synth_skips.yaml -o out-train/skips
extends: ../train_synth_base.yaml
model:
  depth_prefill: bilateral
  predict_residual: true
  decoder_skips: true
synthetic:
  num_scenes: 250
iterations_per_epoch: 450
