#pragma once
// Monocular feature-based visual odometry: ORB with spatial bucketing; a first
// map from the first frame's measured depth, or OpenGV five-point initialisation
// without depth; P3P tracking in RANSAC against a local map, with optical flow
// as a fallback under blur; Ceres (TinySolver) motion-only refinement, Ceres
// local bundle adjustment; relocalisation against the keyframes of the whole
// map that look most alike (a descriptor index, no vocabulary), a five-point
// bridge from the newest keyframe where the map ran thin, and loop closing
// (Sim(3) pose graph in Ceres, then BA over the whole map) when the camera
// comes back to a place it mapped long before.
// OpenGV and Ceres stay in vo/src (pimpl).
//
// Embedding it takes a few lines:
//   s2d::VisualOdometry vo(camera, s2d::VoConfig{});
//   vo.SetKeyframeCallback([](const s2d::Keyframe& kf) { /* densify kf */ });
//   for (...) { s2d::TrackResult r = vo.Track(rgb, t, first ? depth : cv::Mat()); }
//   s2d::Trajectory traj = vo.TrajectoryEstimate();
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "s2d/core/camera.h"
#include "s2d/core/pose.h"

namespace s2d {

struct VoConfig {
  // --- Features ---
  int num_features = 1000;  // ORB keypoints per frame (upper bound)
  int orb_levels = 4;  // ORB pyramid levels (more: slower, and coarse keypoints localise worse)
  double orb_scale_factor = 1.2;  // ORB pyramid scale between levels
  int orb_fast_threshold = 20;    // FAST threshold of ORB (intensity units)
  // Retry threshold when the first pass finds fewer than num_features corners
  // (small or weakly textured images); 0 = no retry. Strong corners first keeps
  // 640x480 tracking fast, the retry keeps 320x240 and bland views tracked.
  int orb_min_fast_threshold = 12;
  bool orb_harris_score = false;  // rank keypoints by Harris (slower; on the test sequences less
                                  // accurate) or FAST score
  int bucket_cols = 8;            // spatial bucketing grid: columns
  int bucket_rows = 6;            // spatial bucketing grid: rows
  // --- Matching ---
  int max_hamming = 80;               // max descriptor distance for a match (bits of 256)
  double ratio_test = 0.8;            // best / second-best distance ratio (1 = off)
  bool cross_check = true;            // initialisation matches must be mutual best
  double search_radius_px = 15;       // projection-guided search window radius, pixels
  double search_radius_lost_px = 40;  // window after a weak frame (relocalisation), pixels
  // --- Initialisation ---
  int init_min_matches = 100;          // matches needed to try a pair
  double init_min_parallax_deg = 0.6;  // median parallax needed to accept a pair, degrees
  int init_min_landmarks = 80;         // triangulated points needed to accept a pair
  int init_max_frames = 30;          // frames to wait for parallax before replacing the first frame
  // A frame with measured depth starts the map by itself: keypoints whose depth
  // is stable within this radius (pixels; max / min <= 1 + init_depth_max_step)
  // become landmarks. A larger radius tolerates colour/depth misregistration.
  bool init_from_depth = true;  // false: measured depth only scales a two-view initialisation
  int init_depth_window_px = 3;
  double init_depth_max_step = 0.05;
  double ransac_threshold_px = 1.5;  // RANSAC inlier threshold (reprojection), pixels
  int ransac_max_iterations = 500;   // RANSAC iteration cap
  double ransac_probability = 0.999;  // RANSAC confidence
  // --- Triangulation / landmarks ---
  double min_triangulation_angle_deg = 1.0;  // parallax for a new landmark, degrees
  double max_reprojection_error_px = 3.0;    // landmark / observation rejection, pixels
  // > 0: new landmarks are matched only on the part of the epipolar line where
  // the keyframe's landmark depths (5th-95th percentile), widened by this
  // factor both ways, put them. 0 (the default): the whole line. On, the
  // textured rooms gain and the kitchen and box maps lose a few mm (docs/results/vo.md).
  double epipolar_depth_margin = 0;
  int min_landmark_observations = 2;         // culled if fewer after cull_after_keyframes
  int cull_after_keyframes = 3;              // keyframes after creation before culling
  // New landmarks are triangulated against up to triangulation_neighbours
  // keyframes among the newest triangulation_window: those sharing the most
  // landmarks and at least half kf_min_translation_ratio * scene depth away.
  int triangulation_neighbours = 3;
  int triangulation_window = 20;
  // A neighbour is skipped when the landmarks both keyframes see, triangulated
  // again from the pair, come out at a median depth off the map's by more than
  // this (a baseline too short for the poses' noise). 0 = off.
  double triangulation_max_pair_scale_error = 0.05;
  // Map-point fusion at each new keyframe: its landmarks and those of its
  // fuse_neighbours most covisible keyframes are projected into each other;
  // a landmark gains the keypoint it lands on, or merges with the landmark
  // that keypoint already holds (one surface point triangulated twice). 0 = off.
  int fuse_neighbours = 0;
  // --- Scale ---
  bool use_first_frame_depth = true;  // apps: pass the first frame's depth as metric_depth
  // apps: pass every frame's depth (RGB-D odometry: the keyframes' measured
  // depth holds the map's scale in BA). Not the paper's protocol; it tells how
  // much of an error is the monocular scale's.
  bool use_every_frame_depth = false;
  double min_depth_m = 0.1;           // valid measured depth range, metres
  double max_depth_m = 20.0;          // valid measured depth range, metres
  int min_scale_samples = 10;         // depth samples needed for a metric scale
  // --- Tracking ---
  int min_tracked_inliers = 30;       // fewer -> LOST
  // Tracking searches the landmarks of the newest ba_window keyframes and of
  // up to local_map_covisible older ones sharing landmarks with the newest
  // (after a loop closure, the old place's keyframes). 0 = recent ones only.
  int local_map_covisible = 5;
  int motion_refine_iterations = 10;  // Ceres TinySolver iterations, motion-only refinement
  double huber_px = 2.0;              // Huber loss width, pixels
  // Constant-velocity prior on the camera centre in tracking, sigma = ratio x
  // median scene depth (0 = off): holds the translation that points seen in a
  // small part of the image leave loose against rotation.
  double motion_prior_depth_ratio = 0.0;
  // Skip P3P RANSAC when refining the constant-velocity prediction keeps this
  // fraction of the matches as inliers (1 = always RANSAC). Faster, but on the
  // synthetic sequences less accurate and more often lost: off by default.
  double guess_min_inlier_ratio = 1.0;
  // Optical flow (pyramidal Lucas-Kanade) of the last frame's map points when
  // ORB matching fails, e.g. under motion blur.
  bool flow_fallback = true;
  int flow_window_px = 21;              // LK window side, pixels
  int flow_levels = 3;                  // LK pyramid levels above the image
  double flow_max_roundtrip_px = 1.0;   // forward-backward flow disagreement allowed, pixels
  // --- Keyframes ---
  double kf_min_tracked_ratio = 0.7;       // new keyframe when inliers < ratio * last keyframe's
  int kf_max_interval = 10;                // new keyframe at least every N frames
  int kf_min_interval = 2;                 // and at most every N frames (unless tracking weakens)
  double kf_min_translation_ratio = 0.06;  // or when moved > ratio * median scene depth
  // --- Bundle adjustment ---
  bool local_ba = true;       // run local BA on every new keyframe
  int ba_window = 12;         // keyframes optimised
  int ba_fixed = 1;           // oldest keyframes of the window held fixed (gauge)
  int ba_max_observers = 20;  // older keyframes seeing the window's landmarks, held fixed (scale)
  double depth_prior_sigma =
      0.02;                // BA weight of measured depth: relative error worth huber_px (0 = off)
  int ba_iterations = 10;  // Ceres iterations per local BA
  bool ba_thread = false;  // run local BA on its own thread (not deterministic; docs/results/vo.md)
  // --- Recovery ---
  // Keyframes tried, most descriptor matches first: the recent ones, then of
  // the 3x as many most alike in the whole map.
  int reloc_keyframes = 5;
  int reloc_ransac_iterations = 3000;  // P3P RANSAC iteration cap when relocalising
  // P3P inliers a relocalisation hypothesis needs; the projection search around
  // it must then find min_tracked_inliers, so a wrong hypothesis is rejected.
  int reloc_min_inliers = 12;
  int reloc_global_every = 5;  // lost frames: every N-th also searches the whole map (1 = each)
  // A lost frame that relocalisation cannot place gets a five-point pose from
  // the newest keyframe, scaled by the landmarks both see, and becomes a
  // keyframe: the same map and scale go on where the map ran thin.
  bool bridge_losses = true;
  // Consecutive LOST frames before a new map segment starts, for maps without
  // metric scale. A map scaled by measured depth is never replaced by a
  // segment without it (its scale would be a guess): the VO keeps relocalising
  // against it, unless a frame brings depth of its own.
  int max_lost_before_reinit = 5;
  // --- Loop closing ---
  // At each keyframe, older keyframes of the segment (at least loop_min_gap
  // keyframes back, sharing fewer than reloc_min_inliers landmarks with it)
  // whose camera lies within loop_max_distance_ratio x scene depth and
  // loop_max_angle_deg of its own, and the loop_place_candidates most alike
  // in appearance wherever they are, are matched by descriptors; the best
  // loop_candidates are verified by P3P and a guided search (loop_min_inliers).
  // A loop corrects the keyframes, landmarks and trajectory by a Sim(3) pose
  // graph (consecutive keyframes keep their relative poses, as firmly as the
  // landmarks they share hold them) and merges the two places' landmarks.
  bool loop_closure = true;
  int loop_min_gap = 30;
  double loop_max_distance_ratio = 0.5;
  double loop_max_angle_deg = 30;
  int loop_candidates = 3;
  // Candidates by appearance (a descriptor index over every keyframe): they
  // find a loop after the drift has carried the map's poses apart. 0 = by
  // pose only.
  int loop_place_candidates = 3;
  int loop_min_inliers = 60;
  double loop_max_scale_change = 0.25;  // larger scale corrections are taken for wrong loops
  bool loop_global_ba = true;           // after a loop: BA over every keyframe of the segment
  // For the callers that end a sequence (s2d vo, densemap, evalmap): one
  // GlobalBundleAdjust() after the last frame. Track() never reads it.
  bool final_global_ba = true;
  // s2d vo: after the final global BA, EstimateFocalScale() and print it.
  bool focal_length_check = true;
  int random_seed = 0;  // RANSAC sampling; another seed shows how much a result owes to chance
  // An image identical to the previous one (a stalling driver repeats frames)
  // keeps the previous pose and is left out of the motion model. Off: on
  // kitchen_sequence (47 repeats) it lost over RANSAC seeds (docs/results/vo.md).
  bool skip_repeated_images = false;

  template <class V>
  void VisitFields(V& v) {
    v("num_features", num_features);
    v("orb_levels", orb_levels);
    v("orb_scale_factor", orb_scale_factor);
    v("orb_fast_threshold", orb_fast_threshold);
    v("orb_min_fast_threshold", orb_min_fast_threshold);
    v("orb_harris_score", orb_harris_score);
    v("bucket_cols", bucket_cols);
    v("bucket_rows", bucket_rows);
    v("max_hamming", max_hamming);
    v("ratio_test", ratio_test);
    v("cross_check", cross_check);
    v("search_radius_px", search_radius_px);
    v("search_radius_lost_px", search_radius_lost_px);
    v("init_min_matches", init_min_matches);
    v("init_min_parallax_deg", init_min_parallax_deg);
    v("init_min_landmarks", init_min_landmarks);
    v("init_max_frames", init_max_frames);
    v("init_from_depth", init_from_depth);
    v("init_depth_window_px", init_depth_window_px);
    v("init_depth_max_step", init_depth_max_step);
    v("ransac_threshold_px", ransac_threshold_px);
    v("ransac_max_iterations", ransac_max_iterations);
    v("ransac_probability", ransac_probability);
    v("min_triangulation_angle_deg", min_triangulation_angle_deg);
    v("max_reprojection_error_px", max_reprojection_error_px);
    v("epipolar_depth_margin", epipolar_depth_margin);
    v("min_landmark_observations", min_landmark_observations);
    v("cull_after_keyframes", cull_after_keyframes);
    v("triangulation_neighbours", triangulation_neighbours);
    v("triangulation_window", triangulation_window);
    v("triangulation_max_pair_scale_error", triangulation_max_pair_scale_error);
    v("fuse_neighbours", fuse_neighbours);
    v("use_first_frame_depth", use_first_frame_depth);
    v("use_every_frame_depth", use_every_frame_depth);
    v("min_depth_m", min_depth_m);
    v("max_depth_m", max_depth_m);
    v("min_scale_samples", min_scale_samples);
    v("min_tracked_inliers", min_tracked_inliers);
    v("local_map_covisible", local_map_covisible);
    v("motion_refine_iterations", motion_refine_iterations);
    v("huber_px", huber_px);
    v("motion_prior_depth_ratio", motion_prior_depth_ratio);
    v("guess_min_inlier_ratio", guess_min_inlier_ratio);
    v("flow_fallback", flow_fallback);
    v("flow_window_px", flow_window_px);
    v("flow_levels", flow_levels);
    v("flow_max_roundtrip_px", flow_max_roundtrip_px);
    v("kf_min_tracked_ratio", kf_min_tracked_ratio);
    v("kf_max_interval", kf_max_interval);
    v("kf_min_interval", kf_min_interval);
    v("kf_min_translation_ratio", kf_min_translation_ratio);
    v("local_ba", local_ba);
    v("ba_window", ba_window);
    v("ba_fixed", ba_fixed);
    v("ba_max_observers", ba_max_observers);
    v("depth_prior_sigma", depth_prior_sigma);
    v("ba_iterations", ba_iterations);
    v("ba_thread", ba_thread);
    v("reloc_keyframes", reloc_keyframes);
    v("reloc_ransac_iterations", reloc_ransac_iterations);
    v("reloc_min_inliers", reloc_min_inliers);
    v("reloc_global_every", reloc_global_every);
    v("bridge_losses", bridge_losses);
    v("max_lost_before_reinit", max_lost_before_reinit);
    v("loop_closure", loop_closure);
    v("loop_min_gap", loop_min_gap);
    v("loop_max_distance_ratio", loop_max_distance_ratio);
    v("loop_max_angle_deg", loop_max_angle_deg);
    v("loop_candidates", loop_candidates);
    v("loop_place_candidates", loop_place_candidates);
    v("loop_min_inliers", loop_min_inliers);
    v("loop_max_scale_change", loop_max_scale_change);
    v("loop_global_ba", loop_global_ba);
    v("final_global_ba", final_global_ba);
    v("focal_length_check", focal_length_check);
    v("random_seed", random_seed);
    v("skip_repeated_images", skip_repeated_images);
  }
  void Check() const;  // throws s2d::Error naming the bad field and value
  // Whether the apps pass frame `index`'s measured depth to Track().
  bool PassesDepthOf(size_t index) const {
    return use_every_frame_depth || (use_first_frame_depth && index == 0);
  }
};

enum class TrackStatus {
  kInitializing,   // no map yet (waiting for a pair with parallax); no pose
  kOk,             // pose tracked
  kLost,           // tracking failed this frame; no pose
  kReinitialized,  // a (new) map segment started at this frame; pose valid
};
const char* TrackStatusName(TrackStatus status);

// How a kOk frame got its pose, in the order they are tried.
enum class TrackMethod {
  kNone,          // no pose, or not tracked (initialisation)
  kMotionModel,   // projection search around the constant-velocity prediction
  kWideSearch,    // wider search around the last pose
  kOpticalFlow,   // KLT from the last frame's tracked points
  kRelocalised,   // descriptor matches against the map's keyframes, P3P
  kBridged,       // five-point pose from the newest keyframe (bridge_losses)
  kRepeated,      // skip_repeated_images: the previous image again, the previous pose
};
const char* TrackMethodName(TrackMethod method);  // "motion model", "wide search", ...

// Where the map's metric scale comes from, fixed when the first map starts.
enum class MapScale {
  kUnit,                // no depth given: the first baseline is the unit
  kFirstKeyframeDepth,  // the depth given with the first keyframe
  kSparseMetricDepth,   // sparse metric depth given with later frames
};
// "unit scale (none given)" / "depth of the first keyframe" / "sparse metric depth"
const char* MapScaleName(MapScale scale);

struct StageTimes {
  double features_ms = 0;  // ORB detection + bucketing + undistortion
  double matching_ms = 0;  // descriptor / projection matching
  double pose_ms = 0;      // RANSAC + motion-only refinement (or initialisation)
  double mapping_ms = 0;   // keyframe insertion, triangulation, culling
  double ba_ms = 0;        // local bundle adjustment (0 when on its own thread)
};

struct TrackResult {
  TrackStatus status = TrackStatus::kInitializing;
  // Valid only when HasPose(); identity otherwise.
  Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
  int num_inliers = 0;   // pose inliers (or initialisation landmarks)
  int num_features = 0;  // keypoints detected
  bool is_keyframe = false;
  // A loop was closed at this keyframe: earlier keyframes' poses and
  // landmarks changed (Keyframes() has them; a dense map should re-stitch).
  bool loop_closed = false;
  int loop_onto_frame = -1;  // the loop's old keyframe (its Track() call index)
  TrackMethod method = TrackMethod::kNone;
  double elapsed_ms = 0;  // whole Track() call
  StageTimes stages;
  bool HasPose() const {
    return status == TrackStatus::kOk || status == TrackStatus::kReinitialized;
  }
};

struct LandmarkObservation {
  int64_t landmark_id = -1;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // raw (distorted) image pixel
  double pixel_sigma =
      1;  // localisation sigma of the keypoint, pixels (its ORB pyramid level's scale)
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();
  // Keyframes that observed it when this keyframe was published. 2 = only the
  // pair it was triangulated from: a young landmark, the least certain one
  // (kitchen_sequence: those that stay at 2 are a third of them more than 10 %
  // off the true depth). 0 = not known (e.g. read from a keyframes file).
  int num_keyframes = 0;
  // The widest angle between two of those keyframes' rays to it, degrees,
  // when this keyframe was published: its depth is known to about
  // (pixel error / focal length) / angle, so a few degrees mean a few per
  // cent (kitchen_sequence: under 3 degrees, 40 % are more than 10 % off).
  double parallax_deg = 0;
  bool from_measured_depth = false;  // back-projected from the depth given to Track()
};

struct Keyframe {
  int frame_index = -1;  // index of the Track() call (0-based)
  double timestamp = 0;  // seconds
  Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
  // How much the map's scale at this keyframe changed since it was first
  // published (a loop closure rescales a monocular map): depth made from its
  // landmarks then, times this, fits the map now (DenseMapper::UpdatePoses).
  double depth_scale = 1;
  cv::Mat rgb;  // CV_8UC3 RGB (shared, not copied)
  std::vector<LandmarkObservation> landmarks;
};

struct VoStatistics {
  int frames = 0;
  int ok = 0;                 // kOk frames
  int lost = 0;               // kLost frames
  int initializing = 0;       // kInitializing frames
  int reinitializations = 0;  // kReinitialized frames (the first initialisation included)
  int relocalizations = 0;    // LOST -> OK without a new segment
  int bridges = 0;  // of them: by a five-point pose from the newest keyframe (bridge_losses)
  // Frames without a pose when tracked (initialising / lost before a new
  // segment) localised afterwards against the new map: in the trajectory.
  int backfilled = 0;
  int loop_closures = 0;  // loops closed (keyframes, landmarks and trajectory corrected)
  int repeated = 0;  // kOk frames whose image repeated the previous one (TrackMethod::kRepeated)
  int keyframes = 0;
  int landmarks = 0;  // landmarks alive now
  StageTimes median;  // per-stage medians over frames, ms
  double median_total_ms = 0;
  double median_tracking_ms =
      0;  // per frame features + matching + pose (no mapping, no BA), median
};

class VisualOdometry {
 public:
  VisualOdometry(const PinholeCamera& camera, const VoConfig& config);
  ~VisualOdometry();
  VisualOdometry(const VisualOdometry&) = delete;
  VisualOdometry& operator=(const VisualOdometry&) = delete;

  // rgb: CV_8UC3 (RGB order) or CV_8UC1, size of the camera. metric_depth:
  // optional CV_32F metres (0 = none), e.g. the first frame's depth for the
  // paper's scale protocol or a low-resolution sensor; empty = none.
  // Never throws on bad image content (black, repeated, textureless): those give
  // kLost / kInitializing. Throws s2d::Error on a wrong image size or type.
  TrackResult Track(const cv::Mat& rgb, double timestamp, const cv::Mat& metric_depth = cv::Mat());

  // Bundle adjustment over every keyframe of the current map segment, its
  // oldest keyframe and the measured depth holding the gauge and the scale
  // (iterations 0: twice ba_iterations). Meant for the end of a sequence: local
  // BA leaves the older keyframes as they were when the window moved on.
  // Track() may go on after it. Returns its milliseconds (0: under 2 keyframes).
  double GlobalBundleAdjust(int iterations = 0);
  // A check of the camera's focal length: GlobalBundleAdjust()'s problem with
  // one more unknown, a common factor on fx and fy, solved on a copy (nothing
  // here changes). Returns that factor: about 1 when the images agree with
  // the camera given, 0.95 when they prefer a focal length 5 % shorter; 0
  // with under 2 keyframes or no usable solution. The map was built with the
  // given focal length and holds on to it, so a far-off one moves only part
  // of the way (box_sequence from 525 px: to 582, its calibration 615): a run
  // with the estimate gets closer.
  double EstimateFocalScale(int iterations = 200) const;
  std::vector<Keyframe> Keyframes() const;  // current state (after BA)
  // Poses of tracked frames only (lost frames are absent, not invented).
  Trajectory TrajectoryEstimate() const;
  // All live landmarks in world coordinates (for landmarks.ply).
  std::vector<Eigen::Vector3d> Landmarks() const;
  MapScale Scale() const;
  std::string ScaleSource() const;  // MapScaleName(Scale()), for reports
  // Fires (on the tracking thread) when a keyframe is inserted, so densify can
  // run as a plug-in while tracking continues.
  void SetKeyframeCallback(std::function<void(const Keyframe&)> callback);
  VoStatistics Statistics() const;

  const VoConfig& config() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace s2d
