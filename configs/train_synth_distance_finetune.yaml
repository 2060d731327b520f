# Fine-tunes the gated model of configs/train_synth.yaml with one more input
# channel: each pixel's distance to the nearest sample (model.sample_distance,
# model_spec.h). The pre-filled channels do not tell the gate where the
# samples are, though both fills are exact there and drift away from them.
# The gated pair's weights start the run (init_weights); the new channel's
# first-layer weights start at zero, so iteration 0 is that model.
# 300 new synthetic rooms; everything else is the base recipe.
# Result (models/README.md): stopped after epoch 1, hold-out RMSE 0.186 m, the
# same as the gated pair.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/train_synth_distance_finetune.yaml -o out-train/distance_finetune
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
  depth_prefill: bilateral+delaunay
  predict_residual: true
  decoder_skips: true
  sample_distance: true
init_weights: models/s2d_rgbd_r18_upproj_synth_pair.s2dm
sampler:
  method: uniform
  num_samples: 200
train_data: synthetic
synthetic:
  seed: 2000          # rooms 2000 .. 2299, none seen by the base run (1000 .. 1299)
  num_scenes: 300
  views_per_scene: 24
  render_width: 320
  render_height: 240
val_data: "synthetic:900000:24"   # the base run's validation rooms
max_val_frames: 24
loss: l1
batch_size: 8
epochs: 2
iterations_per_epoch: 600
learning_rate: 0.005
lr_decay: 0.2
lr_step_epochs: 1
momentum: 0.9
weight_decay: 0.0001
num_threads: 2
num_loader_threads: 2
checkpoint_every_iterations: 10
seed: 4
fp16_export: true
