# Stage 4 (candidate): the shipped synthetic net fine-tuned for what the app
# really feeds it: real Kinect frames and VO-like samples.
# - Data: half the draws from kitchen_sequence frames 0-349 (7-Scenes
#   redkitchen, real Kinect depth with holes; the loss skips them), half from
#   200 synthetic rooms no earlier stage used. Frames 350-399 are a gap and
#   400-499 the kitchen test set: no test frame is a neighbour of a training
#   frame. Never trained on: box_sequence, nyu_five, iclnuim_five, the single
#   TUM/NYU/SUN frames (the out-of-room sets).
# - Samples: per frame one of uniform, orb (strongest corners) and vo (corners
#   spread by the VO's bucketing grid), 50 to 1000 of them (log-uniform), with
#   0.5 % multiplicative depth noise.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/train_shipped_stage4_real.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/real
extends: train_shipped.yaml
init_weights: models/s2d_rgbd_r18_upproj_synth.s2dm   # stage 3, the shipped net
train_data: "synthetic, kitchen_sequence[0:350]"
train_weights: "0.5, 0.5"
synthetic:
  seed: 5200          # rooms 5200 .. 5399, new to every earlier stage
  num_scenes: 200
sampler:
  method: uniform+orb+vo
  num_samples: 50
  num_samples_max: 1000
  depth_noise_rel: 0.005
val_data: "synthetic:900000:48"
loss: rmse
epochs: 3
iterations_per_epoch: 500
learning_rate: 0.002
lr_decay: 0.25
lr_step_epochs: 2     # 0.002 in epochs 1-2, 0.0005 in 3
seed: 9
