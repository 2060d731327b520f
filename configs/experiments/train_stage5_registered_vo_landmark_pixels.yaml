# Result (2026-12-25, CPU): as its noisy twin (registered kitchen orb 0.82x at 200, box
# uniform 1.14 vs 1.18x): on registered frames the VO's depth error is not what costs
# the uniform rows (models/README.md, "The landmarks' pixels with ground-truth depth").
# Not shipped.
# train_stage5_registered_vo_landmarks.yaml with the landmarks' pixels only:
# each sample takes the (registered) ground-truth depth under it
# (landmark_samples_depth), without the VO's triangulation noise. Same
# keyframes files (see that recipe for the VO runs):
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage5_registered_vo_landmark_pixels.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/registered_vo_landmark_pixels
extends: train_stage5_registered_vo_landmarks.yaml
landmark_samples_depth: ground_truth
