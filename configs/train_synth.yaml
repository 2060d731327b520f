# The gated pair (models/s2d_rgbd_r18_upproj_synth_pair.s2dm, shipped until
# 2026-12-13 and the base of the shipped model, which
# train_synth_minmax_finetune.yaml fine-tunes from it): the paper's
# default RGBd network (ResNet-18, UpProj, L1, 200 uniform samples, 228x304),
# random init (no ImageNet weights here), trained on synthetic rooms rendered
# on the fly, with two changes (model_spec.h, models/README.md): the depth
# input is two classical fills of the samples (bilateral and Delaunay, two
# channels) and the head predicts a per-pixel gate between them plus a
# correction (depth_prefill: bilateral+delaunay, predict_residual), and the
# decoder has skip connections (decoder_skips). Untrained it is the mean of
# the two fills; training learns which to trust where.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/train_synth.yaml -o out-train/gated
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
loss: l1            # l1 (the paper), l2, berhu, or rmse (mean of per-image RMSE, the eval metric)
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
