# Result (SEEDS="0 1 2 3" scripts/vo_sweep.sh, median over the seeds): box_sequence 0.61 -> 0.57 %, synthetic seed 1 0.78 -> 0.57; kitchen 1.03 -> 1.84 % at 585 px and 43 frames lost at 575 px (docs/results/vo.md).
# VO with map-point fusion against the 5 most covisible keyframes (docs/results/vo.md: options that are off).
fuse_neighbours: 5
