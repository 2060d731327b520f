# Result (SEEDS="0 1 2 3" scripts/vo_sweep.sh, median over the seeds): kitchen lower at 5 of 7 focal lengths but 1.03 -> 1.41 % at the file's 585 px; box_sequence 0.61 -> 0.67, synthetic seed 1 0.78 -> 2.77, seeds 2 and 4 worse (docs/results/vo.md).
# VO with the constant-velocity centre prior (docs/results/vo.md: options that are off).
motion_prior_depth_ratio: 0.002
