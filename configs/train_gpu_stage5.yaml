# Stage 5, for an accelerator (scripts/train_gpu.py, docs/gpu_training.md):
# the most balanced CPU run so far, trained far longer. That is
# configs/experiments/train_stage4_relative_edge_band_uniform.yaml: stage 4's
# data (real kitchen frames 0-349 + synthetic rooms 5200..5399, half the draws
# each), relative depth (model.normalise_depth_to 2.5), no loss within 6 px of
# a real frame's depth edges and holes, and half the draws with uniform
# samples, the rest orb or vo corners, 50 to 1000 of them. Its 30-minute CPU
# run closed most of the uniform-sample loss of stage 4 but kept less of the
# corner-sample gain; models/README.md named "a longer run of this mix" as
# the next experiment. The VO's landmarks are left out: the one CPU run with
# them lost on every out-of-room set with uniform samples.
# Measured on the CPU at twice the third run's length
# (experiments/train_stage5_cpu_2400.yaml, models/README.md "Stage 5"): the
# corner-sample gain grew (kitchen orb 0.90x at 200) and so did the uniform
# loss at 500 samples (iclnuim_five 1.04x): judge a GPU run on those rows.
# The split of stage 4: frames 350-399 a gap, 400-499 the test set; the
# out-of-room real sets are never trained on.
#   bash scripts/make_gpu_pack.sh ../shared/data     # writes out/gpu/
extends: experiments/train_stage4_relative_edge_band_uniform.yaml
