# Result (2026-12-25, CPU): half the noisy run's uniform loss out of room (box 1.28 ->
# 1.08x at 200) for a little of its corner gain (kitchen orb 0.83 -> 0.88x); still
# loses the uniform rows to the shipped net (models/README.md, "The landmarks' pixels
# with ground-truth depth"). Not shipped.
# train_stage4_vo_landmarks.yaml with the landmarks' pixels only: each sample
# takes the ground-truth depth under it (landmark_samples_depth), so the net
# sees where the VO finds corners without the VO's triangulation noise. Asks
# whether that noise is what taught the landmark nets to distrust dense
# uniform samples. Same keyframes files (see that recipe for the VO runs):
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage4_vo_landmark_pixels.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/vo_landmark_pixels
extends: train_stage4_vo_landmarks.yaml
landmark_samples_depth: ground_truth
