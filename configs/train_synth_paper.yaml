# The paper's input exactly: raw samples in the depth channel, 0 elsewhere.
# Same data and schedule as train_synth_bilateral.yaml (the previously shipped
# model), for the ablation in models/README.md: trained from scratch on a CPU
# budget, this network learns mostly from RGB and makes little use of the samples.
#   s2d train --config configs/train_synth_paper.yaml -o out-train/paper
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
  seed: 1000          # rooms 1000 .. 1000 + num_scenes - 1
  num_scenes: 150
  views_per_scene: 32
  render_width: 320
  render_height: 240
val_data: "synthetic:900000:24"   # hold-out rooms, never used for training
max_val_frames: 24
loss: l1
batch_size: 8
epochs: 6
iterations_per_epoch: 70   # 6 epochs of 560 images, lr / 5 every 2: fits ~1 h of a shared 2-core CPU
learning_rate: 0.01
lr_decay: 0.2
lr_step_epochs: 2
momentum: 0.9
weight_decay: 0.0001
num_threads: 2
num_loader_threads: 1
checkpoint_every_iterations: 10
seed: 1
fp16_export: true
