# Result (2026-12-25, CPU, 50 min): the corner rows gain again (kitchen 400-499 orb
# 0.84 / 0.73 / 0.88x, registered 0.81 / 0.76 / 0.82x), the kitchen uniform row stays at
# 0.84 / 0.89 / 0.94x (goal 0.9 / 0.8 / 0.9) and the out-of-room uniform rows lose a little
# more (box 1.03 / 1.10x at 200 / 500); kitchen map 0.7 cm worse than the shipped net's
# (models/README.md, "Half the landmark share, trained three times as long"). Not shipped.
# train_stage4_vo_landmark_pixels_distance_share035.yaml (the balanced recipe:
# distance channel, 0.35 of the kitchen draws on landmark pixels) trained on
# from its own 1200-iteration net for 2400 more iterations at the lower rates
# (0.0005, then 0.000125 in epoch 3): do the uniform-sample rows it lost come
# back with more training, or is that the mix? Needs that run's net first, as
# --init-weights (without it this recipe starts from the shipped net):
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage4_distance_share035_longer.yaml \
#       --init-weights out-train/vo_landmark_pixels_distance_share035/model.s2dm \
#       --data-root <folder holding kitchen_sequence> -o out-train/distance_share035_longer
extends: train_stage4_vo_landmark_pixels_distance_share035.yaml
epochs: 3
iterations_per_epoch: 800
learning_rate: 0.0005
lr_decay: 0.25
lr_step_epochs: 2
seed: 11
