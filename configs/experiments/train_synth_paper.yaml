# Result: hold-out RMSE 1.103 m after 472 iterations (models/README.md, "What was tried"): with the paper's raw-sample input and a CPU budget the network learns from RGB and ignores its samples.
# The paper's input exactly: raw samples in the depth channel, 0 elsewhere,
# with the data and schedule of train_synth_bilateral.yaml.
#   s2d train --config configs/experiments/train_synth_paper.yaml -o out-train/paper
extends: ../train_synth_base.yaml
synthetic:
  num_scenes: 150
  views_per_scene: 32
epochs: 6
iterations_per_epoch: 70   # 6 epochs of 560 images, lr / 5 every 2: about 1 h of a 2-core CPU
num_loader_threads: 1
