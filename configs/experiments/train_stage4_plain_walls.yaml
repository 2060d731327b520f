# Stage-4 variant: train_stage4_relative_edge_band_uniform.yaml (relative
# depth, the edge band, half the draws uniform samples) with plain walls in
# half of the synthetic rooms' walls and ceilings (synth plain_wall_chance).
# Kitchen's ORB-sample panels show the net inventing structure on walls far
# from any sample; rooms whose walls give ORB nothing teach it that case with
# exact, registered depth.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage4_plain_walls.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/plain_walls
extends: train_stage4_relative_edge_band_uniform.yaml
synthetic:
  plain_wall_chance: 0.5
