# DensemapConfig (apps/densemap_pipeline.h): the default densemap config, plus
# leaving out of the sparse depth the landmarks seen under less than 2 degrees
# of parallax (LandmarkObservation::parallax_deg), whose depth is the least
# certain. Every map gets more accurate and less complete (docs/results/dense_maps.md:
# kitchen 0.047 -> 0.043 m at 63.2 -> 60.5 %, box 0.027 -> 0.023 m at
# 63.1 -> 58.6 %), so it is opt-in.
#   build/apps/s2d evalmap ../shared/data/kitchen_sequence --backends cnn,delaunay --causes \
#     --config configs/experiments/densemap_min_parallax.yaml
min_landmark_parallax_deg: 2
