# The shipped model, stage 1 of 3 (models/README.md): the gated pair,
# models/s2d_rgbd_r18_upproj_synth_pair.s2dm, from random init. The depth input
# is two classical fills of the samples (bilateral and Delaunay) and the head
# predicts a per-pixel gate between them plus a correction; the decoder has
# skip connections (model_spec.h). Untrained it outputs the mean of the two
# fills; training learns from RGB which fill to trust where.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/train_shipped_stage1_pair.yaml -o out-train/pair
extends: train_synth_base.yaml
model:
  depth_prefill: bilateral+delaunay
  predict_residual: true
  decoder_skips: true
