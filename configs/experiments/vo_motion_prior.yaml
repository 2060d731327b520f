# Result: kitchen Sim(3) ATE over seven focal lengths, median 2.62 -> 1.38 %; worse at 585 px (0.68 -> 0.90), on box_sequence (0.60 -> 0.77) and seeds 1, 2 (scripts/vo_sweep.sh; README, VO).
# VO with the constant-velocity centre prior (README, VO: options that are off).
motion_prior_depth_ratio: 0.002
