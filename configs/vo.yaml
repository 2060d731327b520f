# Monocular VO (s2d vo, VisualOdometry). Every field of VoConfig with its default;
# units in the names or comments.

# Features
num_features: 1000  # ORB keypoints per frame (upper bound)
orb_levels: 4  # ORB pyramid levels (more: slower, and coarse keypoints localise worse)
orb_scale_factor: 1.2  # ORB pyramid scale between levels
orb_fast_threshold: 20  # FAST threshold of ORB (intensity units)
orb_min_fast_threshold: 12  # retry threshold when fewer than num_features corners are found (0 = none)
orb_harris_score: false  # rank keypoints by Harris (slower; on the test sequences less accurate) or FAST score
bucket_cols: 8  # spatial bucketing grid: columns
bucket_rows: 6  # spatial bucketing grid: rows

# Matching
max_hamming: 80  # max descriptor distance for a match (bits of 256)
ratio_test: 0.8  # best / second-best distance ratio (1 = off)
cross_check: true  # initialisation matches must be mutual best
search_radius_px: 15  # projection-guided search window radius, pixels
search_radius_lost_px: 40  # window after a weak frame (relocalisation), pixels

# Initialisation
init_min_matches: 100  # matches needed to try a pair
init_min_parallax_deg: 0.6  # median parallax needed to accept a pair (after removing the best rotation), degrees
init_min_landmarks: 80  # triangulated points needed to accept a pair
init_max_frames: 30  # frames to wait for parallax before replacing the first frame
init_from_depth: true  # a frame with depth starts the map by itself (false: depth only scales a two-view start)
init_depth_window_px: 3  # a frame with depth starts the map: keypoints with depth stable within this radius, px
init_depth_max_step: 0.05  # ... stable = max / min depth in the window <= 1 + this
ransac_threshold_px: 1.5  # RANSAC inlier threshold (reprojection), pixels
ransac_max_iterations: 500  # RANSAC iteration cap
ransac_probability: 0.999  # RANSAC confidence

# Triangulation / landmarks
min_triangulation_angle_deg: 1.0  # parallax for a new landmark, degrees
max_reprojection_error_px: 3.0  # landmark / observation rejection, pixels
epipolar_depth_margin: 0  # > 0: new landmarks matched only on the epipolar segment of the keyframe's landmark depths (5-95 %) widened by this factor (configs/experiments/vo_epipolar_segment.yaml; off: README)
min_landmark_observations: 2  # culled if fewer after cull_after_keyframes
triangulation_neighbours: 3  # keyframes new landmarks are triangulated against (most shared landmarks, enough baseline)
triangulation_window: 20  # ... chosen among the newest this many keyframes
triangulation_max_pair_scale_error: 0.05  # skip a neighbour whose pair puts shared landmarks off the map's depth by more (0 = off)
fuse_neighbours: 0  # map-point fusion with this many most covisible keyframes at each new keyframe (0 = off)
cull_after_keyframes: 3  # keyframes after creation before culling

# Scale
use_first_frame_depth: true  # apps: pass the first frame's depth as metric_depth
use_every_frame_depth: false  # apps: pass every frame's depth (RGB-D odometry: measured depth holds the scale; not the paper's protocol)
min_depth_m: 0.1  # valid measured depth range, metres
max_depth_m: 20.0  # valid measured depth range, metres
min_scale_samples: 10  # depth samples needed for a metric scale

# Tracking
local_map_covisible: 5  # after a loop: keyframes of the old place (sharing landmarks with the newest) tracked against too
min_tracked_inliers: 30  # fewer -> LOST
motion_refine_iterations: 10  # Ceres TinySolver (Levenberg-Marquardt) iterations of the motion-only refinement (it stops earlier when converged)
huber_px: 2.0  # Huber loss width, pixels
# Constant-velocity prior on the camera centre while tracking, sigma = ratio x
# median scene depth; 0 = off. 0.002 halves the kitchen Sim(3) error when the
# focal length is 5-15 % off, but costs accuracy on box_sequence and the
# synthetic rooms (docs/results/vo.md), so it is off.
motion_prior_depth_ratio: 0.0
guess_min_inlier_ratio: 1.0  # skip P3P RANSAC when the refined prediction keeps this fraction of matches (1 = always RANSAC; faster, less accurate)
flow_fallback: true  # optical flow of the last frame's map points when ORB matching fails (motion blur)
flow_window_px: 21  # Lucas-Kanade window side, px
flow_levels: 3  # Lucas-Kanade pyramid levels above the image
flow_max_roundtrip_px: 1.0  # forward-backward flow disagreement allowed, px

# Keyframes
kf_min_tracked_ratio: 0.7  # new keyframe when inliers < ratio * last keyframe's
kf_max_interval: 10  # new keyframe at least every N frames
kf_min_interval: 2  # and at most every N frames (unless tracking weakens)
kf_min_translation_ratio: 0.06  # or when moved > ratio * median scene depth

# Bundle adjustment
local_ba: true  # run local BA on every new keyframe
ba_window: 12  # keyframes optimised
ba_fixed: 1  # oldest keyframes of the window held fixed (gauge)
ba_max_observers: 20  # older keyframes seeing the window's landmarks, held fixed (scale)
depth_prior_sigma: 0.02  # BA weight of measured depth: relative error worth huber_px (0 = off)
ba_iterations: 10  # Ceres iterations per local BA
ba_thread: false  # run local BA on its own thread (not deterministic: docs/results/vo.md)

# Recovery
reloc_keyframes: 5  # keyframes of the map with the most descriptor matches tried for relocalisation
reloc_ransac_iterations: 3000  # P3P RANSAC iteration cap when relocalising
reloc_min_inliers: 12  # P3P inliers a relocalisation hypothesis needs (the projection search around it must then find min_tracked_inliers)
bridge_losses: true  # a lost frame relocalisation cannot place: five-point pose from the newest keyframe, scaled by shared landmarks, becomes a keyframe
reloc_global_every: 5  # while lost, every N-th frame also searches all keyframes (the others: the recent ones)
max_lost_before_reinit: 5  # consecutive LOST frames before a new segment starts (maps without metric scale; a depth-scaled map keeps relocalising)

# Loop closing (a keyframe back at a place mapped long before)
loop_closure: true  # Sim(3) pose graph + merge of the two places' landmarks
loop_min_gap: 30  # candidates are at least this many keyframes older
loop_max_distance_ratio: 0.5  # candidate camera within ratio * scene depth of the keyframe's
loop_max_angle_deg: 30  # and its viewing direction within this angle, degrees
loop_candidates: 3  # candidates verified (most descriptor matches first)
loop_place_candidates: 3  # also the keyframes most alike in appearance, wherever their pose (0 = by pose only)
loop_min_inliers: 60  # pose inliers on the old place's landmarks a loop needs
loop_max_scale_change: 0.25  # a larger scale correction is taken for a wrong loop
loop_global_ba: true  # after a loop: BA over every keyframe of the segment
final_global_ba: true  # after the last frame (s2d vo, densemap, evalmap): one BA over every keyframe (kitchen: Sim(3) ATE 0.82 -> 0.78 %, 91 ms)
focal_length_check: true  # s2d vo: the focal length the final BA prefers with fx, fy free (printed, not applied)
random_seed: 0  # RANSAC sampling; runs with other seeds show how much a result owes to chance
skip_repeated_images: false  # an image identical to the previous one keeps its pose and is left out of the motion model (configs/experiments/vo_skip_repeated_images.yaml)
