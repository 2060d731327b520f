# Result: (pending)
# train_stage4_vo_landmarks.yaml with the landmarks' pixels only: each sample
# takes the ground-truth depth under it (landmark_samples_depth), so the net
# sees where the VO finds corners without the VO's triangulation noise. Asks
# whether that noise is what taught the landmark nets to distrust dense
# uniform samples. Same keyframes files (see that recipe for the VO runs):
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage4_vo_landmark_pixels.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/vo_landmark_pixels
extends: train_stage4_vo_landmarks.yaml
landmark_samples_depth: ground_truth
