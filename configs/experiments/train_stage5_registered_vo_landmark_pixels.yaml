# Result: (pending)
# train_stage5_registered_vo_landmarks.yaml with the landmarks' pixels only:
# each sample takes the (registered) ground-truth depth under it
# (landmark_samples_depth), without the VO's triangulation noise. Same
# keyframes files (see that recipe for the VO runs):
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage5_registered_vo_landmark_pixels.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/registered_vo_landmark_pixels
extends: train_stage5_registered_vo_landmarks.yaml
landmark_samples_depth: ground_truth
