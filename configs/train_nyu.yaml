# The paper's NYU Depth v2 setting: RGBd, ResNet-18 UpProj, L1, 200 uniform
# samples, 228x304 crops of 240x320 frames, batch 16, 20 epochs, lr 0.01 x 0.2
# every 5 epochs. Point train_data at the official HDF5 tree
# (nyudepthv2/train/<scene>/*.h5) and val_data at nyudepthv2/val/official.
#   s2d train --config configs/train_nyu.yaml -o runs/nyu_rgbd200
model:
  modality: rgbd
  encoder_layers: 18
  decoder: upproj
  input_height: 228
  input_width: 304
  output_height: 228
  output_width: 304
  resize_height: 240
sampler:
  method: uniform
  num_samples: 200
train_data: data/nyudepthv2/train
val_data: data/nyudepthv2/val/official
max_val_frames: 654
loss: l1            # l1 (the paper), l2, berhu, or rmse (mean of per-image RMSE, the eval metric)
batch_size: 16
epochs: 20
iterations_per_epoch: 0   # one pass over the ~48k training frames
learning_rate: 0.01
lr_decay: 0.2
lr_step_epochs: 5
momentum: 0.9
weight_decay: 0.0001
num_threads: 8
num_loader_threads: 4
checkpoint_every_iterations: 500
seed: 1
