# Result (SEEDS="0 1 2 3" scripts/vo_sweep.sh): kitchen median over 7 focal lengths x 4 RANSAC seeds 1.60 -> 1.80 %, and worse at the file's 585 px on all four seeds (0.68-1.12 -> 1.39-2.66 %); box_sequence and the synthetic rooms have no repeated images and do not change (docs/results/vo.md).
# VO that keeps the previous pose for an image identical to the previous one and leaves it out of the motion model.
skip_repeated_images: true
