# Result: hold-out RMSE 0.186 -> 0.183 m, but MAE worse everywhere and box_sequence 10 % worse (models/README.md, "What was tried"): L2 blends the fills where the gate is unsure.
# Fine-tunes stage 1 of the shipped model with the L2 loss on 300 new rooms.
# L1 makes the gate pick the likelier fill (a median); RMSE is minimised by a
# blend (a mean), so L2 on top should lower RMSE at depth edges.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_synth_finetune_l2.yaml -o out-train/pair_l2
extends: ../train_shipped_stage1_pair.yaml
init_weights: models/s2d_rgbd_r18_upproj_synth_pair.s2dm   # stage 1
synthetic:
  seed: 2000          # rooms 2000 .. 2299, none seen by stage 1 (1000 .. 1299)
loss: l2
epochs: 2
iterations_per_epoch: 500
learning_rate: 0.004
lr_decay: 0.25
lr_step_epochs: 1
seed: 2
