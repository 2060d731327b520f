# Stage-4 variant: the stage-4 recipe with relative depth
# (model.normalise_depth_to): the net sees each frame's depth divided by its
# mean, so it cannot learn the kitchen's depth range as a prior. Tests whether
# that prior is what costs stage 4 its uniform-sample accuracy on the
# close-range box_sequence (2.09x the best fill at 200 samples).
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage4_relative_depth.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/relative
extends: ../train_shipped_stage4_real.yaml
model:
  normalise_depth_to: 2.5   # m: about the training frames' mean depth, so the init net sees familiar values
epochs: 3
iterations_per_epoch: 400
lr_step_epochs: 2     # 0.002 in epochs 1-2, 0.0005 in 3
