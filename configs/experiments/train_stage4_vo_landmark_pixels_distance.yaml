# Result: (pending)
# train_stage4_vo_landmark_pixels.yaml with the distance to the nearest sample
# as an input channel (model.sample_distance; the shipped net's weights for it
# start at zero). The landmark nets trade dense uniform samples for clustered
# corners; told where it is far from any sample, a net might use the image
# there and keep to the samples where they are dense.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage4_vo_landmark_pixels_distance.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/vo_landmark_pixels_distance
extends: train_stage4_vo_landmark_pixels.yaml
model:
  sample_distance: true
