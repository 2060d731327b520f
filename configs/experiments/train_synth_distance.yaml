# Result: hold-out RMSE 0.186 m, the same as stage 1 without the channel (models/README.md, "What was tried"): the network already sees where its two fills agree.
# Stage 1 of the shipped model from scratch with one more input channel: each
# pixel's distance to the nearest sample (model.sample_distance), since the
# pre-filled channels do not say where the samples are.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_synth_distance.yaml -o out-train/distance
extends: ../train_shipped_stage1_pair.yaml
model:
  sample_distance: true
