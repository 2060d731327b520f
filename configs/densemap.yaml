# DensemapConfig (apps/densemap_pipeline.h): `s2d densemap` / `s2d evalmap`.
# Nested sections (vo, densify, mapping) override only the keys they list.
backend: cnn               # gt (ideal) | cnn | torchscript | nearest | delaunay | ipbasic | bilateral
                           # cnn = the shipped model (models/README.md: as good as the bilateral fill, not better)
model_path: models/s2d_rgbd_r18_upproj_synth.s2dm   # relative: current folder, then an installed share/s2d, then the repository
max_frames: 0              # 0 = all frames
camera: ""                 # "" = the sequence's intrinsics, else fx,fy,cx,cy[,k1,k2,p1,p2[,k3]] (--camera)
register_depth: ""         # "" = depth registered to colour, else the depth camera's fx,fy,cx,cy and the colour
                           # camera's x,y,z in its frame (--register-depth; scripts/rgbd_edge_alignment.py)
pose_source: vo            # vo | gt (ground-truth poses for stitching)
restitch_final_poses: true # re-fuse at the end with the BA-refined keyframe poses
min_sparse_samples: 20     # keyframes with fewer landmarks in view are not densified
isolated_landmark_neighbours: 0   # > 0: a young landmark (2 keyframes) off by more than the tolerance from each
isolated_landmark_tolerance: 0.1  # of its N nearest in the image is not densified (6: kitchen 8.1 -> 7.2 cm, box loses; README)
min_landmark_parallax_deg: 0   # > 0: landmarks seen under less parallax are not densified (2: more accurate, less complete; README)
queue_capacity: 4          # keyframes waiting for densify + mapping (tracking blocks when full)
preview_every: 5           # previews of every n-th densified keyframe in <out>/keyframes (0 = none)
ply_ascii: false           # map.ply as ASCII (default: binary little-endian; both read by PCL, MeshLab, CloudCompare)
evaluate: true             # ATE and map accuracy where the sequence has ground truth
gt_frame_step: 5           # ground-truth map from every n-th frame
gt_voxel_size_m: 0.01      # voxel of the ground-truth map, metres
gt_max_depth_m: 10.0       # depth range of the ground-truth map, metres (apart from mapping.max_depth_m)
completeness_threshold_m: 0.05  # a GT point is covered by a map point within this, metres
synth_frames: 300          # frames of the default synthetic sequence (no sequence argument)
synth_seed: 1              # its scene seed
vo:
  use_first_frame_depth: true   # the paper's scale protocol: metric depth of the first frame
  use_every_frame_depth: false  # RGB-D odometry: every frame's depth (measured depth holds the scale)
densify:
  num_threads: 1   # LibTorch threads of the densify worker: VO has the other core (2 spin in OpenMP barriers)
  max_distance_to_sample_px: 0  # trusted region = convex hull of the samples (no cap)
  confidence_disagreement: 0.05 # confidence also halves per 5 % the densifier departs from the Delaunay fill
mapping:
  voxel_size_m: 0.02
  pixel_stride: 2
  max_depth_step: 0.03   # flying pixels on depth edges: mean map error -20 %, completeness -2 points (densemap_pipeline.h)
  depth_ramp_reach_px: 8  # ... and edges smoothed over many pixels: 8 px apart more than 10 % (kitchen cnn 4.6 -> 3.9 cm; README)
  max_depth_ramp: 0.1
  free_space_max_violations: 5   # drop points 5 keyframes see past (kitchen cnn: median 8.1 -> 6.2 cm; README)
  free_space_tolerance: 0.1      # ... by more than this fraction of their depth
  free_space_min_margin_m: 0.15  # ... and more than this, metres
  occluded_max_violations: 3     # drop points behind what 3 others map in front (kitchen cnn: 6.3 -> 5.0 cm; README)
  redundant_below_confidence: 0.25  # where keyframes overlap, points under this confidence give way to a more confident view
  mesh: true             # also fuse a TSDF beside the points map: mesh.ply (truncation_m, min_keyframes, ...)
  remove_outliers: false
