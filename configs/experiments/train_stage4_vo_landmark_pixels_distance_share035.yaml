# Result: (pending)
# train_stage4_vo_landmark_pixels_distance.yaml with half the landmark share
# (0.35 of the kitchen draws take a keyframe's landmark pixels): does a
# smaller share of clustered corners buy back the uniform-sample rows while
# the distance channel keeps the corner gain?
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage4_vo_landmark_pixels_distance_share035.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/vo_landmark_pixels_distance_share035
extends: train_stage4_vo_landmark_pixels_distance.yaml
landmark_samples_share: 0.35
