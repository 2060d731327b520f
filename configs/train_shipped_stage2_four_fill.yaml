# The shipped model, stage 2 of 3 (models/README.md): the four-fill L1 net,
# models/s2d_rgbd_r18_upproj_synth_minmax_l1.s2dm, fine-tuned from stage 1.
# Beside the bilateral and Delaunay fills the network sees the nearest and the
# farthest sample within one sample spacing: at a depth edge, where both fills
# blur or carry one side's depth across, these hold the foreground's and the
# background's depth, and the head learns per pixel when to snap to one. The
# stage-1 weights load by net surgery (the new input and head channels start
# at zero). The model is the export after epoch 2, the validation pick.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/train_shipped_stage2_four_fill.yaml -o out-train/four_fill
extends: train_shipped_stage1_pair.yaml
model:
  depth_prefill: bilateral+delaunay+minmax
init_weights: models/s2d_rgbd_r18_upproj_synth_pair.s2dm   # stage 1
synthetic:
  seed: 4000          # rooms 4000 .. 4399, new to stage 1 and to the experiments before
  num_scenes: 400
epochs: 2
learning_rate: 0.005
seed: 6
