# The recipe of the shipped model (configs/train_synth.yaml: same data, seeds
# and schedule, from random init) with one more input channel: each pixel's
# distance to the nearest sample (model.sample_distance, model_spec.h). The
# two pre-filled channels do not tell the gate where the samples are, though
# both fills are exact there and drift away from them.
# Result (models/README.md, "What was tried"): hold-out RMSE 0.186 m, the same
# as the shipped model, so it is not shipped.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/train_synth_distance.yaml -o out-train/distance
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
sampler:
  method: uniform
  num_samples: 200
train_data: synthetic
synthetic:
  seed: 1000          # rooms 1000 .. 1000 + num_scenes - 1
  num_scenes: 300
  views_per_scene: 24
  render_width: 320
  render_height: 240
val_data: "synthetic:900000:24"   # hold-out rooms, never used for training
max_val_frames: 24
loss: l1
batch_size: 8
epochs: 3
iterations_per_epoch: 1000
learning_rate: 0.01
lr_decay: 0.2
lr_step_epochs: 2
momentum: 0.9
weight_decay: 0.0001
num_threads: 2
num_loader_threads: 2
checkpoint_every_iterations: 10
seed: 1
fp16_export: true
