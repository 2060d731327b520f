# Stage-4 variant: train_stage4_vo_landmarks.yaml with the VO's landmarks taken
# from rendered sequences instead of kitchen_sequence: there the ground truth
# is exact and registered to colour, so a landmark's error is its own. Six
# synthetic rooms (seeds 6000-6005, new to every other run), 300 frames each,
# VO with the default config and with keyframes every 1-2 frames; they get a
# fifth of the draws, the synthetic pool and the kitchen frames 0.4 each.
# Prepare (out/train_data_root holds links to the sequences):
#   s2d synth -o out/synth_vo/room<S> --seed <S>                  (S = 6000..6005)
#   s2d vo out/synth_vo/room<S> -o out/synth_vo/vo<S>
#   s2d vo out/synth_vo/room<S> --config out/vo_train/dense_kf_seed0.yaml -o out/synth_vo/vo_dense<S>
#     (dense_kf_seed0.yaml: kf_max_interval: 2, kf_min_interval: 1)
#   mkdir -p out/train_data_root/synth_vo; ln -s <kitchen_sequence> out/train_data_root/
#   ln -s $PWD/out/synth_vo/room<S> out/train_data_root/synth_vo/
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage4_synthetic_vo_landmarks.yaml \
#       --data-root out/train_data_root -o out-train/synthetic_vo_landmarks
extends: train_stage4_relative_edge_band_uniform.yaml
train_data: "synthetic, kitchen_sequence[0:350], synth_vo/room6000, synth_vo/room6001, synth_vo/room6002, synth_vo/room6003, synth_vo/room6004, synth_vo/room6005"
train_weights: "0.4, 0.4, 0.0333, 0.0333, 0.0333, 0.0333, 0.0333, 0.0333"
landmark_samples: "synth_vo/room6000=out/synth_vo/vo6000/keyframes.txt,
  synth_vo/room6000=out/synth_vo/vo_dense6000/keyframes.txt,
  synth_vo/room6001=out/synth_vo/vo6001/keyframes.txt,
  synth_vo/room6001=out/synth_vo/vo_dense6001/keyframes.txt,
  synth_vo/room6002=out/synth_vo/vo6002/keyframes.txt,
  synth_vo/room6002=out/synth_vo/vo_dense6002/keyframes.txt,
  synth_vo/room6003=out/synth_vo/vo6003/keyframes.txt,
  synth_vo/room6003=out/synth_vo/vo_dense6003/keyframes.txt,
  synth_vo/room6004=out/synth_vo/vo6004/keyframes.txt,
  synth_vo/room6004=out/synth_vo/vo_dense6004/keyframes.txt,
  synth_vo/room6005=out/synth_vo/vo6005/keyframes.txt,
  synth_vo/room6005=out/synth_vo/vo_dense6005/keyframes.txt"
landmark_samples_share: 0.7
