# Fine-tunes the shipped synthetic model (models/s2d_rgbd_r18_upproj_synth.s2dm)
# on NYU Depth v2: the fastest way to a NYU model on a CPU, since the network
# already knows how to choose between its four fills and only has to adapt to
# real images. The architecture must be the shipped model's (s2d info prints
# it); data, batch and threads are train_nyu.yaml's.
#   s2d train --config configs/train_nyu_finetune.yaml -o runs/nyu_finetune
extends: train_nyu.yaml
model:
  first_layer: conv
  depth_prefill: bilateral+delaunay+minmax
  predict_residual: true
  decoder_skips: true
init_weights: models/s2d_rgbd_r18_upproj_synth.s2dm
epochs: 4
learning_rate: 0.002
lr_step_epochs: 2
