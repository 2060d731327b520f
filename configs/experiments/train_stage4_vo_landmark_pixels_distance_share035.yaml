# Result (2026-12-25, CPU): kitchen 400-499 orb 0.89 / 0.79 / 0.90x (the goal for that
# row), box uniform back to the shipped net's 1.01x at 200, but iclnuim_five and the
# synthetic hold-out still lose with uniform samples (0.93, 0.85x at 200) and the kitchen
# map is 0.45 cm worse (models/README.md, "The landmarks' pixels with the distance to the
# nearest sample"). Not shipped.
# train_stage4_vo_landmark_pixels_distance.yaml with half the landmark share
# (0.35 of the kitchen draws take a keyframe's landmark pixels): does a
# smaller share of clustered corners buy back the uniform-sample rows while
# the distance channel keeps the corner gain?
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage4_vo_landmark_pixels_distance_share035.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/vo_landmark_pixels_distance_share035
extends: train_stage4_vo_landmark_pixels_distance.yaml
landmark_samples_share: 0.35
