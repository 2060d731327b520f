# Result (2026-12-24, CPU): kitchen 400-499 orb 0.92 / 0.93 / 0.90 x the best fill
# (shipped 1.04 / 1.00 / 1.04); its other rows were not measured (models/README.md,
# "Registered kitchen frames"). Not shipped.
# The third run's recipe (../train_gpu_stage5.yaml, 1200 iterations: relative
# depth, the edge band, half the draws uniform) with kitchen_sequence's depth
# registered to its colour images (the fit of scripts/rgbd_edge_alignment.py,
# docs/datasets.md): is the uniform-sample loss on registered out-of-room data
# the kitchen frames' misregistration, which teaches the net that depth edges
# and colour edges need not meet?
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage5_registered_kitchen.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/registered
extends: ../train_gpu_stage5.yaml
register_depth: "kitchen_sequence[0:350]=585,585,320,240,0.03,0,0"
sequence_camera: "kitchen_sequence[0:350]=526.5,526.5,322,238"
