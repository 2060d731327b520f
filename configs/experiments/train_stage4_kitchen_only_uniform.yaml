# Result (2026-12-25, CPU, 31 min): kitchen 400-499 uniform 0.85 / 0.89 / 0.94x the best
# fill, where every mix was; its own training frames 0.81 / 0.83 / 0.87x; the registered
# test frames 1.06x at 200 (models/README.md, "A kitchen specialist"). Not shipped.
# A diagnostic, not a candidate: the stage-4 recipe on kitchen frames 0-349
# alone, uniform samples only (50-1000 per frame). Does a net that has seen
# nothing but this room and this sampler get further on the kitchen test
# frames with uniform samples than the mixes (every one: 0.89-0.91x the best
# fill at 200, goal 0.8x), where the depth edges lie off the colour edges?
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage4_kitchen_only_uniform.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/kitchen_only_uniform
extends: ../train_shipped_stage4_real.yaml
train_data: "kitchen_sequence[0:350]"
train_weights: "1"
sampler:
  method: uniform
