# Result (SEEDS="0 1 2 3" scripts/vo_sweep.sh, median over the seeds): kitchen lower at 5 of 7 focal lengths but 1.03 -> 1.40 % at 585 px with frames lost; box_sequence 0.61 -> 0.67, synthetic seed 1 0.78 -> 1.42 (docs/results/vo.md).
# VO with both the centre prior and map-point fusion (docs/results/vo.md: options that are off).
motion_prior_depth_ratio: 0.002
fuse_neighbours: 5
