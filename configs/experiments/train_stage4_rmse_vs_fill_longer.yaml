# Result (2026-12-25, CPU, 49 min): every row within 0.02x of the 1200-iteration run's
# (models/README.md, "Each image weighed by its fill"): with this loss the run has
# settled. Not shipped.
# train_stage4_rmse_vs_fill.yaml trained on from its own 1200-iteration net for
# 2400 more iterations at the lower rates (0.0005, then 0.000125 in epoch 3),
# as train_stage4_distance_share035_longer.yaml did with plain RMSE: there more
# training moved every row further to the corners' side; does it with the
# loss weighed by each image's fill? Needs that run's net, as --init-weights:
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage4_rmse_vs_fill_longer.yaml \
#       --init-weights out-train/rmse_vs_fill/model.s2dm \
#       --data-root <folder holding kitchen_sequence> -o out-train/rmse_vs_fill_longer
extends: train_stage4_distance_share035_longer.yaml
loss: rmse_vs_fill
