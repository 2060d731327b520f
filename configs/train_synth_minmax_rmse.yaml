# The shipped model (models/s2d_rgbd_r18_upproj_synth.s2dm): trains the
# four-fill L1 net (configs/train_synth_minmax_finetune.yaml) on with
# `loss: rmse`, the mean over images of each image's RMSE, which is the metric
# of the goal (s2d eval's RMSE column). L1 makes the gate pick the likelier
# fill where the fills disagree (a median); where RGB cannot tell which side of
# a depth edge a pixel is on, a blend has the lower squared error. L2 would
# blend too, but pools the batch's pixels, so a few hard views (a pillar before
# a wall of its colour) dominate it; per-image RMSE weights views as the metric
# does. Its gradient norm is about L1's, hence an L1-like lr.
# Run on 2026-12-13 as `epochs: 3`, then `--resume`d with the committed
# `epochs: 5`; the shipped file is the export after epoch 5, the epoch with the
# lowest validation RMSE (models/README.md).
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/train_synth_minmax_rmse.yaml -o out-train/rmse
#   cp out-train/rmse/model.s2dm models/s2d_rgbd_r18_upproj_synth.s2dm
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
init_weights: models/s2d_rgbd_r18_upproj_synth_minmax_l1.s2dm   # the four-fill L1 net (train_synth_minmax_finetune.yaml)
sampler:
  method: uniform
  num_samples: 200
train_data: synthetic
synthetic:
  seed: 4800          # rooms 4800 .. 5199: new to every earlier run
  num_scenes: 400
  views_per_scene: 24
  render_width: 320
  render_height: 240
val_data: "synthetic:900000:48"   # rooms 900000..900005, never trained on
max_val_frames: 48
loss: rmse
batch_size: 8
epochs: 5              # run as 3, then --resume with 5 (the lr of an epoch does not depend on epochs)
iterations_per_epoch: 800
learning_rate: 0.004
lr_decay: 0.25
lr_step_epochs: 2      # 0.004 in epochs 1-2, 0.001 in 3-4, 0.00025 in 5
momentum: 0.9
weight_decay: 0.0001
num_threads: 2
num_loader_threads: 2
checkpoint_every_iterations: 10
seed: 8
fp16_export: true
