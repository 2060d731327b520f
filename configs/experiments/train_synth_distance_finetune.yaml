# Result: hold-out RMSE 0.186 m, the same as stage 1, after one epoch (models/README.md, "What was tried"); stopped.
# Fine-tunes stage 1 of the shipped model with the sample-distance input
# channel of train_synth_distance.yaml; the new channel's first-layer weights
# start at zero, so iteration 0 is stage 1.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_synth_distance_finetune.yaml -o out-train/distance_finetune
extends: train_synth_finetune_l2.yaml
model:
  sample_distance: true
loss: l1
iterations_per_epoch: 600
learning_rate: 0.005
lr_decay: 0.2
seed: 4
