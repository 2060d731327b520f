# Result (models/README.md, "Stage 5"): the same ratios as the noisy third run to 0.01x (iclnuim_five uniform 0.89 / 0.94x at 200 / 500, synthetic hold-out 0.83 / 0.88x): the noise is not the uniform-sample loss; not shipped.
# Stage 5 without the 0.5 % multiplicative noise on the training samples,
# 1200 iterations as the third run (train_stage4_relative_edge_band_uniform.yaml):
# is the uniform-sample loss at 200-500 samples the noise? Evaluation samples
# are noise-free, and a net taught to distrust many noisy samples may under-use
# many exact ones.
#   OMP_WAIT_POLICY=PASSIVE s2d train --config configs/experiments/train_stage5_no_sample_noise.yaml \
#       --data-root <folder holding kitchen_sequence> -o out-train/stage5_no_noise
extends: ../train_gpu_stage5.yaml
sampler:
  depth_noise_rel: 0
