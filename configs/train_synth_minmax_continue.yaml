# Tried on 2026-12-13, NOT shipped (models/README.md, "What was tried"):
# trains the then shipped four-fill L1 net (configs/train_synth_minmax_finetune.yaml)
# on with the same recipe on 400 more new rooms, at a constant lr 0.005 (that
# run's validation RMSE was still falling at that lr). Validation: 48 views
# of 6 rooms, twice the earlier runs', because one room's error moves the
# 24-frame figure by several per cent. Run as `epochs: 3`, then `--resume`d
# with `epochs: 4`; the lr is the same in every epoch, so the first N epochs
# do not depend on `epochs`.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/train_synth_minmax_continue.yaml -o out-train/continue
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
init_weights: models/s2d_rgbd_r18_upproj_synth_minmax_l1.s2dm   # the four-fill L1 net, shipped then
sampler:
  method: uniform
  num_samples: 200
train_data: synthetic
synthetic:
  seed: 4400          # rooms 4400 .. 4799: new to every earlier run
  num_scenes: 400
  views_per_scene: 24
  render_width: 320
  render_height: 240
val_data: "synthetic:900000:48"   # rooms 900000..900005, never trained on
max_val_frames: 48
loss: l1
batch_size: 8
epochs: 4
iterations_per_epoch: 1000
learning_rate: 0.005
lr_decay: 0.2
lr_step_epochs: 5      # no step within the run
momentum: 0.9
weight_decay: 0.0001
num_threads: 2
num_loader_threads: 2
checkpoint_every_iterations: 10
seed: 7
fp16_export: true
