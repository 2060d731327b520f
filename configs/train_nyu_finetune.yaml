# Fine-tunes the shipped synthetic model (models/s2d_rgbd_r18_upproj_synth.s2dm)
# on NYU Depth v2: the fastest way to a NYU model on a CPU, since the network
# already knows how to choose between its four fills and only has to adapt to
# real images. The architecture must be the shipped model's (s2d info prints
# it). Point train_data at the official HDF5 tree (nyudepthv2/train/<scene>/*.h5)
# and val_data at nyudepthv2/val/official.
#   s2d train --config configs/train_nyu_finetune.yaml -o runs/nyu_finetune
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
init_weights: models/s2d_rgbd_r18_upproj_synth.s2dm
sampler:
  method: uniform
  num_samples: 200
train_data: data/nyudepthv2/train
val_data: data/nyudepthv2/val/official
max_val_frames: 654
loss: l1
batch_size: 16
epochs: 4
iterations_per_epoch: 0   # one pass over the ~48k training frames
learning_rate: 0.002
lr_decay: 0.2
lr_step_epochs: 2
momentum: 0.9
weight_decay: 0.0001
num_threads: 8
num_loader_threads: 4
checkpoint_every_iterations: 500
seed: 1
