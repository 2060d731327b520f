# Result (200 samples, ratio to the best fill): box_sequence uniform 1.26x (stage 4: 2.09x, shipped 1.01x), kitchen 400-499 orb 0.94x (stage 4: 0.89x); not shipped (models/README.md).
# Stage-4 variant: a fifth of the draws real instead of half, no depth noise,
# 800 iterations. Tests whether the candidate's uniform-sample regression
# (box_sequence 2.09x) comes from the share of kitchen frames.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage4_less_real.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/less_real
extends: ../train_shipped_stage4_real.yaml
train_weights: "0.8, 0.2"
sampler:
  depth_noise_rel: 0
epochs: 2
iterations_per_epoch: 400
lr_step_epochs: 1     # 0.002 in epoch 1, 0.0005 in 2
