# RGB-D odometry: every frame's measured depth goes to the VO, and the
# keyframes' depth holds the map's scale in BA. Not the paper's protocol (the
# first frame's depth only); it tells how much of a trajectory or map error is
# the monocular scale's (docs/results/vo.md, "The kitchen's rotation deficit
# is in its data").
#   s2d vo <sequence> --config configs/experiments/vo_every_frame_depth.yaml
use_every_frame_depth: true
