# Stage-4 variant: train_stage4_relative_edge_band.yaml with half the draws
# uniform samples instead of a third (the sampler list draws each entry
# equally often). Tests whether the uniform-sample accuracy lost on registered
# data comes from the share of uniform draws.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage4_relative_edge_band_uniform.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/edge_band_uniform
extends: train_stage4_relative_edge_band.yaml
sampler:
  method: uniform+uniform+orb+vo
# Result (models/README.md): most of the uniform loss comes back (synthetic
# hold-out 0.83x, box_sequence 0.96x at 200 samples) but the corner gain
# shrinks (kitchen test orb 0.93x); not shipped.
