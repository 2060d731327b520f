# Result: kitchen median over seven focal lengths 2.62 -> 1.46 %; worse at 585 px (0.68 -> 1.46), on box_sequence (0.60 -> 0.65) and seeds 2, 4 (scripts/vo_sweep.sh; README, VO).
# VO with both the centre prior and map-point fusion (README, VO: options that are off).
motion_prior_depth_ratio: 0.002
fuse_neighbours: 5
