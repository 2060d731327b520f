# The recipe of the shipped model, models/s2d_rgbd_r18_upproj_synth.s2dm
# (stage 3 of 3; stages 1 and 2 are train_shipped_stage1_pair.yaml and
# train_shipped_stage2_four_fill.yaml, and the stage-2 model ships as the
# init_weights below). It trains the four-fill net on with `loss: rmse`, the
# mean of per-image RMSE, which is the metric s2d eval reports. L1 makes the
# gate pick the likelier fill where the fills disagree (a median); where RGB
# cannot tell which side of a depth edge a pixel is on, a blend has the lower
# squared error. L2 blends too but pools the batch's pixels, so a few hard
# views dominate it; per-image RMSE weights the views as the metric does. Its
# gradient norm is about L1's, hence an L1-like lr. The shipped file is the
# export after epoch 5, the epoch with the lowest validation RMSE.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/train_shipped.yaml -o out-train/shipped
#   cp out-train/shipped/model.s2dm models/s2d_rgbd_r18_upproj_synth.s2dm
extends: train_shipped_stage2_four_fill.yaml
init_weights: models/s2d_rgbd_r18_upproj_synth_minmax_l1.s2dm   # stage 2
synthetic:
  seed: 4800          # rooms 4800 .. 5199, new to every earlier run
val_data: "synthetic:900000:48"   # rooms 900000..900005: one room moves 24 frames' figure by several per cent
max_val_frames: 48
loss: rmse
epochs: 5
iterations_per_epoch: 800
learning_rate: 0.004
lr_decay: 0.25      # 0.004 in epochs 1-2, 0.001 in 3-4, 0.00025 in 5
seed: 8
