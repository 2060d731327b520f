#pragma once
// The VO -> DenseMapper (sparse depth -> densify -> mapping) chain behind
// `s2d densemap` (the only place that joins our VO to mapping), callable from tests.
#include <optional>
#include <string>
#include <vector>

#include "model_path.h"
#include "s2d/core/config.h"
#include "s2d/core/metrics.h"
#include "s2d/densify/depth_predictor.h"
#include "s2d/mapping/dense_map.h"
#include "s2d/mapping/dense_mapper.h"
#include "s2d/vo/visual_odometry.h"

namespace s2d::app {

// Densified depth blends foreground and background across depth edges; the
// map drops those pixels (default synthetic sequence, cnn: mean map error
// 0.146 -> 0.118 m, completeness 72.2 -> 70.0 %), and likewise the ramps a
// densifier smooths an edge into: depths 8 px apart that differ by more than
// 10 % (kitchen_sequence, cnn: 0.046 -> 0.039 m at 64.6 -> 61.2 %,
// box_sequence 0.028 -> 0.023 m, every synthetic room better). A point that 5 other
// keyframes see past is a wrong prediction floating in free space
// (kitchen_sequence, cnn: map median 0.081 -> 0.062 m at 69.3 -> 68.1 %
// completeness; box_sequence unchanged), and a point behind the surface 3
// other keyframes map in front of it along its own ray was predicted too far
// (kitchen 0.063 -> 0.050 m at 68.2 -> 65.3 %, box 0.030 -> 0.027 m; README
// "Dense maps"). Where keyframes overlap, a point with confidence under 0.25
// gives way to a more confident keyframe's view of the same place (kitchen
// 0.050 -> 0.047 m at 65.3 -> 63.2 %, the synthetic rooms 0.6-1.5 cm better,
// box 0.3 mm worse). The points map is the more complete one; a TSDF fused
// beside it gives mesh.ply.
inline MappingConfig DensemapMappingDefaults() {
  MappingConfig mapping;
  mapping.max_depth_step = 0.03;
  mapping.depth_ramp_reach_px = 8;
  mapping.free_space_max_violations = 5;
  mapping.occluded_max_violations = 3;
  mapping.redundant_below_confidence = 0.25;
  mapping.mesh = true;
  return mapping;
}

// The mapper's predictor (one LibTorch thread), with a confidence that also
// falls where the densifier departs from the Delaunay fill, which is what the
// redundancy check above compares.
inline DepthPredictorOptions DensemapPredictorDefaults() {
  DepthPredictorOptions options = DenseMapperPredictorDefaults();
  options.confidence_disagreement = 0.05;
  return options;
}

// Where the stitching poses come from.
enum class PoseSource {
  kVo,  // the VO keyframe poses (re-stitched with the BA-refined ones at the end)
  kGt,  // the sequence's ground-truth poses (isolates densification from VO error)
};
// Where the depth of the sparse samples comes from.
enum class LandmarkDepth {
  kVo,  // the VO's triangulated landmarks
  // Ground-truth depth at the pixels of the VO's landmarks: same pixels, true
  // depth (in the VO's scale when the poses are the VO's, see KeyframeFeed).
  kGt,
};
// "vo" / "gt" -> enum; throws s2d::Error naming `field` for anything else.
PoseSource ParsePoseSource(const std::string& name, const std::string& field = "pose_source");
LandmarkDepth ParseLandmarkDepth(const std::string& name,
                                 const std::string& field = "landmark_depth");
const char* Name(PoseSource source);
const char* Name(LandmarkDepth source);

struct DensemapConfig {
  // Densifier: any DepthPredictor backend, or "gt" (the frame's ground-truth
  // depth inside the same trusted region: the ideal densifier, for evaluation).
  // Default: the shipped model (models/README.md: on depth, better than every
  // classical fill; README, "Measured numbers": on maps).
  std::string backend = "cnn";
  std::string model_path = kShippedModel;  // relative: cwd, installed data, repo (model_path.h)
  int max_frames = 0;          // frames of the sequence to use (0 = all)
  // The sequence's intrinsics overridden ("fx,fy,cx,cy[,k1,k2,p1,p2[,k3]]"),
  // and its depth registered into the colour camera ("fx,fy,cx,cy,x,y,z",
  // SequenceOptions::depth_registration); "" = as the sequence has them.
  std::string camera;
  std::string register_depth;
  // "vo": stitch with the VO keyframe poses; "gt": with ground-truth poses
  // (isolates densification from VO error; needs a sequence with poses and
  // depth: the VO landmark depths are brought to metres per keyframe with the
  // median GT / VO depth ratio at the landmarks, so the VO's scale and its drift
  // count as pose error).
  std::string pose_source = "vo";
  // "vo": the sparse samples are the VO's landmark depths; "gt": ground-truth
  // depth at the same pixels (evaluation: separates landmark-depth error from
  // the densifier's; needs a sequence with ground-truth depth).
  std::string landmark_depth = "vo";
  // Evaluation, only where the samples are ground-truth depth (landmark_depth
  // gt, evalmap --causes' third run): each true depth times 1 + N(0,
  // landmark_noise), and a landmark_outliers share of them 10-40 % nearer or
  // farther (half each); seeded by the frame index. How much landmark error
  // of a known kind costs the map (internal::PerturbSamples). 0 = exact.
  double landmark_noise = 0;
  double landmark_outliers = 0;
  bool restitch_final_poses = true;  // re-fuse at the end with the BA-refined keyframe poses
  // Fusion weight of each pixel = the densifier's confidence (mapping.fusion
  // tsdf; densify.confidence_*), else 1.
  bool weight_by_confidence = true;
  int min_sparse_samples = 20;  // keyframes with fewer projected landmarks are not densified
  // > 0: a young landmark (seen by only the 2 keyframes it was triangulated
  // from) whose depth differs by more than the tolerance (relative) from each
  // of its this many nearest landmarks in the image is not densified
  // (internal::DropIsolatedYoungLandmarks). Off by default: it sharpens room-
  // scale maps (kitchen_sequence, the synthetic rooms) but costs close-range,
  // cluttered scenes completeness (box_sequence; docs/results/dense_maps.md).
  int isolated_landmark_neighbours = 0;
  double isolated_landmark_tolerance = 0.1;
  // > 0: landmarks seen under a narrower parallax than this (degrees,
  // LandmarkObservation::parallax_deg) are not densified, unless from measured
  // depth. Off by default: at 2 degrees every map gets more accurate and less
  // complete (kitchen 0.047 -> 0.043 m at 63.2 -> 60.5 %, box 0.027 -> 0.023
  // m at 63.1 -> 58.6 %; README "Dense maps").
  double min_landmark_parallax_deg = 0;
  int queue_capacity = 4;       // keyframes waiting for densify + mapping (tracking blocks when full)
  int preview_every = 5;        // write previews of every n-th densified keyframe (0 = none)
  bool ply_ascii = false;       // map.ply as ASCII instead of binary little-endian
  // Evaluation where the sequence has ground truth.
  bool evaluate = true;            // ATE + map accuracy/completeness
  int gt_frame_step = 5;           // GT map from every n-th frame
  double gt_voxel_size_m = 0.01;   // voxel of the GT map, metres
  // Depth range of the GT map, metres: its own, so that mapping.max_depth_m
  // changes the map and not the surface it is measured against.
  double gt_max_depth_m = 10.0;
  double completeness_threshold_m = 0.05;  // GT point counts as covered within this, metres
  // Built-in default sequence (no sequence argument).
  int synth_frames = 300;  // frames of the default synthetic sequence
  int synth_seed = 1;      // its scene seed

  VoConfig vo;
  // backend/model_path above override densify.backend/model_path.
  DepthPredictorOptions densify = DensemapPredictorDefaults();  // 1 LibTorch thread
  MappingConfig mapping = DensemapMappingDefaults();

  template <class V>
  void VisitFields(V& v) {
    v("backend", backend);
    v("model_path", model_path);
    v("max_frames", max_frames);
    v("camera", camera);
    v("register_depth", register_depth);
    v("pose_source", pose_source);
    v("landmark_depth", landmark_depth);
    v("landmark_noise", landmark_noise);
    v("landmark_outliers", landmark_outliers);
    v("restitch_final_poses", restitch_final_poses);
    v("weight_by_confidence", weight_by_confidence);
    v("min_sparse_samples", min_sparse_samples);
    v("isolated_landmark_neighbours", isolated_landmark_neighbours);
    v("isolated_landmark_tolerance", isolated_landmark_tolerance);
    v("min_landmark_parallax_deg", min_landmark_parallax_deg);
    v("queue_capacity", queue_capacity);
    v("preview_every", preview_every);
    v("ply_ascii", ply_ascii);
    v("evaluate", evaluate);
    v("gt_frame_step", gt_frame_step);
    v("gt_voxel_size_m", gt_voxel_size_m);
    v("gt_max_depth_m", gt_max_depth_m);
    v("completeness_threshold_m", completeness_threshold_m);
    v("synth_frames", synth_frames);
    v("synth_seed", synth_seed);
    v("vo", vo);
    v("densify", densify);
    v("mapping", mapping);
  }
  void Check() const;  // throws s2d::Error naming the bad field
  // landmark_noise / landmark_outliers act on ground-truth samples only:
  // throws unless a run has them (landmark_depth gt, or evalmap --causes'
  // third run, `separating_causes`), so that they are never silently ignored.
  void CheckPerturbationApplies(bool separating_causes) const;
  PoseSource poses() const { return ParsePoseSource(pose_source); }
  LandmarkDepth landmarks() const { return ParseLandmarkDepth(landmark_depth); }
};

struct StageTime {
  std::string name;
  double total_ms = 0;  // wall
  int calls = 0;
  double cpu_ms = 0;    // CPU of the thread that ran it (LibTorch's extra threads not included)
};

struct DensemapResult {
  std::string sequence;         // path or "default synthetic"
  std::string backend;
  PoseSource poses = PoseSource::kVo;
  LandmarkDepth landmarks = LandmarkDepth::kVo;
  double min_confidence = 0;  // densify.min_confidence: trusted = hull ∩ confidence >= it
  int frames = 0;
  int tracked = 0;
  int lost = 0;
  int initializing = 0;
  int keyframes = 0;
  int densified_keyframes = 0;
  int far_samples_dropped = 0;  // landmark samples beyond mapping.max_depth_m, not densified
  int isolated_landmarks_dropped = 0;  // young landmarks agreeing with none of their neighbours
  int low_parallax_landmarks_dropped = 0;  // under min_landmark_parallax_deg
  size_t map_points = 0;
  double wall_s = 0;            // VO + densify + mapping (+ writing), without evaluation
  double frames_per_second = 0;
  // CPU time, less sensitive to other load than wall time: the whole process
  // (all threads, evaluation excluded) and the tracking thread inside Track().
  double cpu_s = 0;
  double tracking_cpu_s = 0;
  // frames / max(tracking_cpu_s, cpu_s / 2): the rate 2 otherwise idle cores
  // could sustain if tracking overlaps everything else perfectly.
  double two_core_bound_fps = 0;
  std::vector<StageTime> stages;
  std::string scale_source;
  // Empty where there is no ground truth, or the trajectory could not be
  // evaluated (fewer than 3 matched poses): never a report of zeros.
  std::optional<TrajectoryErrors> ate;
  std::optional<MapAccuracy> map_accuracy;  // after the Sim(3) alignment of the trajectory
  std::optional<MapAccuracy> mesh_accuracy;  // the mesh's vertices, the same alignment
  double map_scale = 1;         // GT metres per map unit used to align the map
  double densify_mae_m = 0;     // mean |dense - gt| inside the trusted region (GT depth)
  // Set by RunEvalmap: the keyframes came from one VO pass shared by every
  // backend; wall_s is then this backend's densify + mapping pass only.
  bool shared_vo_pass = false;
  double vo_wall_s = 0;         // that VO pass, seconds
  size_t mesh_triangles = 0;    // fusion tsdf or mapping.mesh
  std::string map_path, report_path, views_path, trajectory_path;
  std::string mesh_path;  // fusion tsdf or mapping.mesh: mesh.ply
};

// Runs the whole chain on `sequence_path` (any OpenSequence layout) and writes
// out_dir/{map.ply, mesh.ply (fusion tsdf or mapping.mesh), trajectory.txt,
// keyframes/, report.md, map_views.png} as one unit (RunOutputs: the previous run's files are
// replaced, manifest.txt is written last; a failed run leaves them as they were).
// Throws s2d::Error for an unreadable or empty sequence, a missing model, ...
DensemapResult RunDensemap(const std::string& sequence_path, const std::string& out_dir,
                           const DensemapConfig& config, bool show_progress = true);

// One way of stitching the shared keyframes in `s2d evalmap`.
struct EvalmapSetting {
  PoseSource poses = PoseSource::kVo;
  LandmarkDepth landmarks = LandmarkDepth::kVo;
  // densify.min_confidence of this setting; < 0: the config's. Raising it
  // trades completeness for accuracy (the report's curve).
  double min_confidence = -1;
  // "vo_poses_vo_landmarks", "gt_poses_gt_landmarks_min_confidence_0.5", ...:
  // the output sub-folder
  std::string Name() const;
};
// Every setting once per threshold (empty: the settings as they are).
std::vector<EvalmapSetting> WithMinConfidences(const std::vector<EvalmapSetting>& settings,
                                               const std::vector<double>& thresholds);
// The three settings that separate the causes of map error: (VO poses, VO
// landmarks) - (GT poses, VO landmarks) = error from the poses; (GT poses, VO
// landmarks) - (GT poses, GT landmarks) = error from the landmark depth; at
// (GT poses, GT landmarks), backend X - backend gt = error from the densifier.
std::vector<EvalmapSetting> CauseSeparationSettings();

// `s2d evalmap`: VO runs once over the sequence (or its first max_frames); its
// keyframes (image, pose, landmarks) are kept and every backend densifies and
// maps exactly those keyframes, so the results differ by the densifier only.
struct EvalmapResult {
  std::string sequence;
  int frames = 0, tracked = 0, lost = 0, initializing = 0;
  int vo_track_calls = 0;    // VisualOdometry::Track calls over all backends
  int keyframes = 0;         // VO keyframes handed to every backend
  double vo_wall_s = 0;      // the single VO pass (with frame loading), seconds
  std::vector<StageTime> vo_stages;
  std::vector<EvalmapSetting> settings;   // in the requested order
  std::vector<DensemapResult> backends;  // per setting, the backends in the requested order
  std::vector<std::string> failures;     // "<backend>: <error>" for backends that threw
  std::string report_path;
  std::string curve_path;  // kConfidenceCurveFile, when the settings hold several thresholds
};

// The distinct min_confidence values (>= 0) of the settings, ascending.
std::vector<double> ConfidenceThresholds(const std::vector<EvalmapSetting>& settings);
// With several thresholds evalmap also draws map accuracy (median) against
// completeness, one curve per backend and setting, a point per threshold.
inline constexpr char kConfidenceCurveFile[] = "confidence_curve.png";
void WriteConfidenceCurve(const EvalmapResult& result, const std::string& path);

// Writes out_dir/<backend>/{map.ply, report.md, ...} per backend and
// out_dir/report.md (the side-by-side table), as one unit (a backend that
// fails leaves no folder). Needs GT depth and poses.
// `settings` empty: the config's pose_source and landmark_depth; more than one
// setting: out_dir/<setting>/<backend>/, and with all of
// CauseSeparationSettings() the report adds the table of error causes.
EvalmapResult RunEvalmap(const std::string& sequence_path, const std::string& out_dir,
                         const DensemapConfig& config, const std::vector<std::string>& backends,
                         bool show_progress = true,
                         const std::vector<EvalmapSetting>& settings = {});

std::string FormatEvalmapReport(const EvalmapResult& result, const DensemapConfig& config);

// Writes the default synthetic sequence (config.synth_*) into `dir` unless it is
// already there; returns dir.
std::string EnsureDefaultSequence(const std::string& dir, const DensemapConfig& config);

// report.md text of a result.
std::string FormatReport(const DensemapResult& result, const DensemapConfig& config);

}  // namespace s2d::app
