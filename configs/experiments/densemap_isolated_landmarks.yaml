# DensemapConfig (apps/densemap_pipeline.h): the default densemap config, plus
# the opt-in filter of isolated young landmarks (docs/results/dense_maps.md: kitchen
# and the synthetic rooms gain about 1 cm of map median, box_sequence loses
# 12 points of completeness).
#   build/apps/s2d evalmap ../shared/data/kitchen_sequence --backends cnn,delaunay --causes \
#     --config configs/experiments/densemap_isolated_landmarks.yaml
isolated_landmark_neighbours: 6
isolated_landmark_tolerance: 0.1
