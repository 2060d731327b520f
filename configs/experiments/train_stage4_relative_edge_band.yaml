# Stage-4 variant: relative depth (train_stage4_relative_depth.yaml) and, on the
# real kitchen frames, no loss within 6 px of a depth edge or hole
# (sensor_edge_margin_px). Tests whether kitchen_sequence's unregistered colour
# and depth (the depth edge a few pixels off the colour edge) are what cost
# the relative-depth net its uniform-sample accuracy on registered data
# (synthetic hold-out 0.91x, iclnuim_five 1.05x at 200 samples; shipped 0.80x, 0.86x).
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage4_relative_edge_band.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/edge_band
extends: train_stage4_relative_depth.yaml
sensor_edge_margin_px: 6
