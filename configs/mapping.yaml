# MappingConfig (mapping/include/s2d/mapping/dense_map.h): back-projection and
# voxel fusion of densified keyframes.
voxel_size_m: 0.02         # fusion voxel edge, metres (0: keep every point; else in [0.001, 10])
min_depth_m: 0.1           # depths outside [min, max] are not mapped, metres
max_depth_m: 10.0          # metres
pixel_stride: 2            # back-project every n-th pixel in x and y
max_depth_step: 0.03       # drop depth-edge ("flying") pixels: 4-neighbour jump > 3 % of the depth (0 = keep)
depth_ramp_reach_px: 0    # > 0: also drop pixels whose depth differs from the pixel this far away in x or y (s2d densemap: 8)
max_depth_ramp: 0.1        # ... by more than this fraction of their depth (a depth edge smoothed over many pixels)
min_voxel_points: 1        # voxels with fewer fused points are dropped
free_space_max_violations: 0  # drop points this many keyframes see past (0 = off; s2d densemap: 5)
free_space_tolerance: 0.1  # ... by more than this fraction of their depth
free_space_min_margin_m: 0.15  # ... and more than this, metres
occluded_max_violations: 0  # drop a keyframe's points behind what this many others map in front (0 = off; s2d densemap: 3)
redundant_below_confidence: 0  # where keyframes overlap, drop points under this confidence seen better by another (0 = off; s2d densemap: 0.25)
keep_keyframe_clouds: true # keep per-keyframe clouds so the map can be re-stitched with refined poses
remove_outliers: false     # statistical outlier removal (PCL) on the final cloud
outlier_neighbors: 16      # k of the outlier filter
outlier_std_ratio: 2.0     # drop points with mean k-NN distance > mean + ratio * std
mesh: false                # also fuse a TSDF beside the points map, for Mesh() / mesh.ply (s2d densemap: true)
