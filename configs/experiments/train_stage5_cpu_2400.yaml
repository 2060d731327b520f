# Stage 5 on the CPU, twice as long as the 30-minute run it repeats
# (train_stage4_relative_edge_band_uniform.yaml: 1200 iterations): does a
# longer run of this mix keep the corner-sample gain and win back the
# uniform-sample loss? 3 x 800 iterations, lr 0.002, 0.0005 in epoch 3.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage5_cpu_2400.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/stage5_cpu
extends: ../train_gpu_stage5.yaml
# Result (models/README.md, "Stage 5"): better than the shipped net on every
# kitchen and box row (kitchen orb 0.90x, uniform 0.90x at 200) and with
# corners almost everywhere, but the uniform loss at 200-500 samples grew
# (iclnuim_five 0.95 / 1.04x, synthetic hold-out 0.84 / 0.91x); not shipped.
iterations_per_epoch: 800
