# A fine-tune of the shipped model with Kinect-like sensor effects on half of
# its synthetic frames (train.sensor_effects: holes on dark surfaces,
# disparity quantisation, colour/depth misregistration, vignetting, motion
# blur, JPEG). Tests whether frames closer to Kinect footage help the real
# sets (kitchen, box_sequence, nyu_five) without the real frames' room prior.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_synth_sensor_effects.yaml \
#       -o out-train/sensor_effects
extends: ../train_shipped.yaml
init_weights: models/s2d_rgbd_r18_upproj_synth.s2dm   # the shipped model
synthetic:
  seed: 6200          # rooms 6200 .. 6399, new to every earlier run
  num_scenes: 200
sensor_effects:
  probability: 0.5
epochs: 3
iterations_per_epoch: 400
learning_rate: 0.001
lr_decay: 0.25
lr_step_epochs: 2     # 0.001 in epochs 1-2, 0.00025 in 3
seed: 11
