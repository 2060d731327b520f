# Result: 2026-12-17 models/README.md "The VO's own landmarks as samples"; rerun
# 2026-12-24 with landmark samples beyond 10 m dropped, the same ratios to a few
# hundredths ("Registered kitchen frames"). Not shipped.
# Stage-4 variant: train_stage4_relative_edge_band_uniform.yaml (relative depth,
# the edge band on real frames, half the draws uniform) where a kitchen frame
# the VO made a keyframe takes that keyframe's own landmarks as its samples
# with probability 0.7: real triangulated depth with its noise, at the pixels
# the VO tracks. Tests whether training on the app's actual input helps on it.
# The keyframes files come from four VO runs over the training frames only
# (default config, and keyframes every 1-2 frames with RANSAC seeds 0, 1, 2):
#   s2d vo "kitchen_sequence[0:350]" -o out/vo_train/kitchen_default
#   s2d vo "kitchen_sequence[0:350]" --config out/vo_train/dense_kf_seed<N>.yaml -o out/vo_train/kitchen_dense<N>
#     (dense_kf_seed<N>.yaml: kf_max_interval: 2, kf_min_interval: 1, random_seed: N)
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage4_vo_landmarks.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/vo_landmarks
extends: train_stage4_relative_edge_band_uniform.yaml
landmark_samples: "kitchen_sequence[0:350]=out/vo_train/kitchen_default/keyframes.txt,
  kitchen_sequence[0:350]=out/vo_train/kitchen_dense0/keyframes.txt,
  kitchen_sequence[0:350]=out/vo_train/kitchen_dense1/keyframes.txt,
  kitchen_sequence[0:350]=out/vo_train/kitchen_dense2/keyframes.txt"
landmark_samples_share: 0.7
