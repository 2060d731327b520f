# Result: hold-out RMSE 0.181 m (validation pick, epoch 4) vs 0.182 m for stage 2, worse on box_sequence (0.065 vs 0.062 m) (models/README.md, "What was tried"): not shipped.
# Trains stage 2 of the shipped model on with its own L1 recipe on 400 more
# new rooms at a constant lr 0.005, validated on 48 views of 6 rooms.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_synth_minmax_continue.yaml -o out-train/continue
extends: ../train_shipped_stage2_four_fill.yaml
init_weights: models/s2d_rgbd_r18_upproj_synth_minmax_l1.s2dm   # stage 2
synthetic:
  seed: 4400          # rooms 4400 .. 4799, new to every earlier run
val_data: "synthetic:900000:48"
max_val_frames: 48
epochs: 4
lr_step_epochs: 5      # no step within the run
seed: 7
