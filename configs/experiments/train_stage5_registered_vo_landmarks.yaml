# Result (2026-12-24, CPU): registered kitchen 400-499 orb 0.82 / 0.82 / 0.81 x the
# best fill, but uniform samples lose out of room (box 1.18x, nyu_five 1.03x at 200) and
# the kitchen map is 0.8 cm worse than the shipped net's (models/README.md,
# "Registered kitchen frames"). Not shipped.
# train_stage5_registered_kitchen.yaml where a kitchen frame the VO made a
# keyframe takes that keyframe's landmarks as its samples with probability
# 0.7, as train_stage4_vo_landmarks.yaml does on the frames as given. There the
# net learned to distrust samples; the suspected cause was the misregistration
# at the colour corners the landmarks sit on. The keyframes come from four VO
# runs over the training frames only, on the registered sequence:
#   R="--camera 526.5,526.5,322,238 --register-depth 585,585,320,240,0.03,0,0"
#   s2d vo "kitchen_sequence[0:350]" $R -o out/vo_train_registered/kitchen_default
#   s2d vo "kitchen_sequence[0:350]" $R --config out/vo_train_registered/dense_kf_seed<N>.yaml \
#       -o out/vo_train_registered/kitchen_dense<N>
#     (dense_kf_seed<N>.yaml: kf_max_interval: 2, kf_min_interval: 1, random_seed: N; N = 0, 1, 2)
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage5_registered_vo_landmarks.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/registered_vo_landmarks
extends: train_stage5_registered_kitchen.yaml
landmark_samples: "kitchen_sequence[0:350]=out/vo_train_registered/kitchen_default/keyframes.txt,
  kitchen_sequence[0:350]=out/vo_train_registered/kitchen_dense0/keyframes.txt,
  kitchen_sequence[0:350]=out/vo_train_registered/kitchen_dense1/keyframes.txt,
  kitchen_sequence[0:350]=out/vo_train_registered/kitchen_dense2/keyframes.txt"
landmark_samples_share: 0.7
