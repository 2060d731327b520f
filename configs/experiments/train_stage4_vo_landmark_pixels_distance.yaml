# Result (2026-12-25, CPU): the largest corner-sample gain so far, kitchen 400-499 orb
# 0.87 / 0.74 / 0.88x the best fill at 50 / 200 / 500 (the issue's goal for that row),
# synthetic hold-out orb 0.83x at 200; uniform samples still lose out of room (box 1.06x,
# iclnuim_five 0.95x at 200) and the kitchen map is 0.8 cm worse (models/README.md,
# "The landmarks' pixels with the distance to the nearest sample"). Not shipped.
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
