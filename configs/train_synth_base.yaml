# What every synthetic training recipe shares (the others start with
# `extends:` of this file or of a file that extends it): the paper's RGBd
# network (ResNet-18 encoder, UpProj decoder, L1 loss, 200 uniform samples,
# 228x304 crops of frames resized to height 240), random init (no ImageNet
# weights), trained on synthetic rooms rendered on the fly and validated on
# rooms 900000.. that no recipe trains on. On its own it trains the paper's
# input (raw samples in the depth channel).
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
sampler:
  method: uniform
  num_samples: 200
train_data: synthetic
synthetic:
  seed: 1000          # rooms seed .. seed + num_scenes - 1
  num_scenes: 300
  views_per_scene: 24
  render_width: 320
  render_height: 240
val_data: "synthetic:900000:24"   # rooms never used for training
max_val_frames: 24
loss: l1            # l1 (the paper), l2, berhu, rmse (mean of per-image RMSE, the eval metric) or rmse_vs_fill (each image's RMSE weighed by 1 / its better fill's; needs the gated fills)
batch_size: 8
epochs: 3
iterations_per_epoch: 1000
learning_rate: 0.01
lr_decay: 0.2
lr_step_epochs: 2   # lr x lr_decay every this many epochs
momentum: 0.9
weight_decay: 0.0001
num_threads: 2
num_loader_threads: 2
checkpoint_every_iterations: 10
seed: 1
fp16_export: true
