# New landmarks matched only on the epipolar segment where the keyframe's
# landmark depths (5th-95th percentile, divided and multiplied by 3) project,
# not on the whole line (docs/results/vo.md: "New landmarks on the epipolar segment").
# Eight RANSAC seeds (scripts/vo_sweep.sh): the textured rooms lose no frame
# (193 before) and 13 of 18 Sim(3) ATE medians fall, but the kitchen and box
# maps (s2d evalmap, cnn) lose 3.5 and 0.7 mm, so it is not the default.
epipolar_depth_margin: 3.0
