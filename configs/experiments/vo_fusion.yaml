# Result: kitchen median over seven focal lengths 2.62 -> 1.55 %, box_sequence 0.60 -> 0.55; worse at 585 px (0.68 -> 1.38) and on seeds 1, 2, 4 (scripts/vo_sweep.sh; README, VO).
# VO with map-point fusion against the 5 most covisible keyframes (README, VO: options that are off).
fuse_neighbours: 5
