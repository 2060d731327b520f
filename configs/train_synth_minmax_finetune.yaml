# The four-fill L1 net (models/s2d_rgbd_r18_upproj_synth_minmax_l1.s2dm; shipped until
# 2026-12-13, now the start of the shipped model, train_synth_minmax_rmse.yaml). Fine-tunes the
# gated pair (configs/train_synth.yaml, models/s2d_rgbd_r18_upproj_synth_pair.s2dm) into a
# four-fill net: depth_prefill bilateral+delaunay+minmax adds, beside the
# bilateral and Delaunay fills, the nearest and the farthest sample within one
# sample spacing. At a depth edge both fills blur or carry one side's depth
# across it (the pillar room of the hold-out); the window min and max are the
# foreground's and the background's depth there, and the head learns, per
# pixel, when to snap to one of them (model_spec.h, predict_residual). The
# model file's weights load by net surgery: the two new input channels and
# the two new head channels start at zero, so training starts next to the
# gated pair. Everything else is the base recipe: L1, same network.
# Run on 2026-12-13 with epochs: 3 (lr 0.001 in the third); validation RMSE
# after each epoch 0.1348 / 0.1300 / 0.1328 m, so the model is the
# epoch-2 export. The first two epochs do not depend on `epochs`, so this
# config (epochs: 2) gives that model.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/train_synth_minmax_finetune.yaml -o out-train/minmax
model:
  modality: rgbd
  encoder_layers: 18
  first_layer: conv
  decoder: upproj
  input_height: 228
  input_width: 304
  output_height: 228
  output_width: 304
  resize_height: 240
  depth_prefill: bilateral+delaunay+minmax
  predict_residual: true
  decoder_skips: true
init_weights: models/s2d_rgbd_r18_upproj_synth_pair.s2dm
sampler:
  method: uniform
  num_samples: 200
train_data: synthetic
synthetic:
  seed: 4000          # rooms 4000 .. 4399: none seen by the base run or the L2 fine-tunes
  num_scenes: 400
  views_per_scene: 24
  render_width: 320
  render_height: 240
val_data: "synthetic:900000:24"   # the base run's validation rooms
max_val_frames: 24
loss: l1
batch_size: 8
epochs: 2
iterations_per_epoch: 1000
learning_rate: 0.005
lr_decay: 0.2
lr_step_epochs: 2
momentum: 0.9
weight_decay: 0.0001
num_threads: 2
num_loader_threads: 2
checkpoint_every_iterations: 10
seed: 6
fp16_export: true
