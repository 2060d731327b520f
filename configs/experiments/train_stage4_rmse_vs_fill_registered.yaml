# Result (2026-12-25, CPU, 25 min): the synthetic hold-out comes back to the shipped
# net's (0.175 m at 200), but the registered kitchen frames with uniform samples gain
# only 2 mm (0.168 vs the shipped net's 0.162 m at 200) and nyu_five orb loses at 50
# (models/README.md, "Each image weighed by its fill"). Not shipped.
# train_stage4_rmse_vs_fill.yaml on kitchen_sequence's depth projected into its
# colour camera (the fit of scripts/rgbd_edge_alignment.py, docs/datasets.md),
# with the landmark pixels of VO runs over those registered frames. The
# weighed net still loses the registered kitchen frames with uniform samples
# (0.171 vs 0.162 m at 200), where the bilateral fill follows colour edges that
# now meet the depth edges: trained on frames whose edges do not meet, the net
# may have learned not to trust them. The keyframes are those of
# train_stage5_registered_vo_landmarks.yaml (its comment has the four VO runs).
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage4_rmse_vs_fill_registered.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/rmse_vs_fill_registered
extends: train_stage4_rmse_vs_fill.yaml
register_depth: "kitchen_sequence[0:350]=585,585,320,240,0.03,0,0"
sequence_camera: "kitchen_sequence[0:350]=526.5,526.5,322,238"
landmark_samples: "kitchen_sequence[0:350]=out/vo_train_registered/kitchen_default/keyframes.txt,
  kitchen_sequence[0:350]=out/vo_train_registered/kitchen_dense0/keyframes.txt,
  kitchen_sequence[0:350]=out/vo_train_registered/kitchen_dense1/keyframes.txt,
  kitchen_sequence[0:350]=out/vo_train_registered/kitchen_dense2/keyframes.txt"
