# Fine-tunes the gated model of configs/train_synth.yaml with the L2 loss on
# 300 new synthetic rooms. L1 (the paper's default) makes the gate pick the
# more likely fill where the two disagree, i.e. the conditional median; RMSE,
# the metric of the paper's tables, is minimised by the conditional mean, so a
# short L2 run on top blends the two fills where the choice is uncertain
# (mostly at depth edges). Everything but the loss, data seed, schedule and
# init is the base recipe. Result (models/README.md): RMSE 0.186 -> 0.183 m on
# the synthetic hold-out, but MAE up everywhere and box_sequence 10 % worse, so
# it was not shipped.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/train_synth_finetune_l2.yaml -o out-train/gated_l2
# init_weights: the gated pair, i.e. the base run (train_synth.yaml, 3000 iterations).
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
loss: l2
batch_size: 8
epochs: 2
iterations_per_epoch: 500
learning_rate: 0.004
lr_decay: 0.25
lr_step_epochs: 1
momentum: 0.9
weight_decay: 0.0001
num_threads: 2
num_loader_threads: 2
checkpoint_every_iterations: 10
seed: 2
fp16_export: true
