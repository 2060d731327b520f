# Result (2026-12-25, CPU, 26 min): the uniform rows out of room come back (box 0.94x,
# nyu_five 0.88x, iclnuim_five 0.87x at 200) and the kitchen map is not worse (0.0450 m),
# but most of the corner gain goes (kitchen 400-499 orb 0.97 / 0.92 / 0.94x) and the
# synthetic hold-out with uniform samples loses (0.82 vs 0.80x at 200) (models/README.md,
# "Each image weighed by its fill"). Not shipped.
# train_stage4_vo_landmark_pixels_distance_share035.yaml (same data, seed and
# length) with loss rmse_vs_fill: each image's RMSE weighed by 1 / the RMSE of
# its better classical fill. Every landmark recipe so far gained with corner
# samples and lost with uniform ones, more so at 500 samples than at 50: under
# plain RMSE the images with large errors (few or clustered samples) carry the
# gradient, and those with many samples, whose fill is already good, barely
# count. The goal is a ratio to the best fill; this loss weighs every image by
# exactly that.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage4_rmse_vs_fill.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/rmse_vs_fill
extends: train_stage4_vo_landmark_pixels_distance_share035.yaml
loss: rmse_vs_fill
