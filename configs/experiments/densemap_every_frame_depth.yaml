# The dense-map pipeline on RGB-D odometry: every frame's measured depth goes to
# the VO (vo_every_frame_depth.yaml). Not the paper's protocol; the map then
# tells how much of its error is the monocular scale's (docs/results/vo.md,
# "The kitchen's rotation deficit is in its data").
#   s2d evalmap <sequence> --backends cnn,delaunay --config configs/experiments/densemap_every_frame_depth.yaml
vo:
  use_every_frame_depth: true
