// The densemap pipeline's reporting: report.md of `s2d densemap` and of
// `s2d evalmap` (with the table of error causes), and the keyframe previews.
#include <algorithm>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "densemap_internal.h"
#include "s2d/core/image_io.h"
#include "s2d/core/plot.h"

namespace s2d::app {

namespace internal {
namespace {
// Sparse samples drawn bigger so that they are visible in a preview.
cv::Mat SparsePreview(const cv::Mat& sparse, double max_m) {
  cv::Mat grown;
  cv::dilate(sparse, grown, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
  return ColorizeDepth(grown, 0, max_m);
}

double Percentile99(const cv::Mat& depth) {
  std::vector<float> v;
  for (int r = 0; r < depth.rows; r += 4)
    for (int c = 0; c < depth.cols; c += 4)
      if (depth.at<float>(r, c) > 0) v.push_back(depth.at<float>(r, c));
  if (v.empty()) return 1;
  std::nth_element(v.begin(), v.begin() + v.size() * 99 / 100, v.end());
  return v[v.size() * 99 / 100];
}
}  // namespace

void WriteKeyframePreviews(const std::string& base, const cv::Mat& rgb, const DensifiedKeyframe& d) {
  const double max_m = Percentile99(d.depth);
  WriteRgb(base + "_rgb.jpg", rgb);
  WriteImage(base + "_sparse.png", SparsePreview(d.sparse, max_m));
  cv::Mat dense_vis = ColorizeDepth(d.depth, 0, max_m);
  WriteImage(base + "_dense.png", dense_vis);
  cv::Mat trusted_vis = dense_vis * 0.3;
  dense_vis.copyTo(trusted_vis, d.trusted);
  WriteImage(base + "_trusted.png", trusted_vis);
}
}  // namespace internal

namespace {
// ", perturbed: ..." when landmark_noise / landmark_outliers are set, else "".
std::string PerturbationText(const DensemapConfig& config) {
  if (!(config.landmark_noise > 0) && !(config.landmark_outliers > 0)) return "";
  char text[160];
  std::snprintf(text, sizeof(text),
                " perturbed: x (1 + N(0, %.3f)), %.1f %% of the samples 10-40 %% off",
                config.landmark_noise, 100 * config.landmark_outliers);
  return text;
}

double MsPerCall(const std::vector<StageTime>& stages, const std::string& name, bool cpu = false) {
  for (const StageTime& s : stages)
    if (s.name == name && s.calls) return (cpu ? s.cpu_ms : s.total_ms) / s.calls;
  return 0;
}

const DensemapResult* FindRun(const EvalmapResult& r, const std::string& backend, PoseSource poses,
                              LandmarkDepth landmarks, double min_confidence) {
  for (const DensemapResult& b : r.backends)
    if (b.backend == backend && b.poses == poses && b.landmarks == landmarks &&
        b.min_confidence == min_confidence)
      return &b;
  return nullptr;
}

// The min_confidence values the runs used, ascending.
std::vector<double> RunThresholds(const EvalmapResult& r) {
  std::vector<double> out;
  for (const DensemapResult& b : r.backends)
    if (std::find(out.begin(), out.end(), b.min_confidence) == out.end())
      out.push_back(b.min_confidence);
  std::sort(out.begin(), out.end());
  return out;
}

// Empty unless the result holds the three cause-separation settings; one row
// per backend and min_confidence.
std::string FormatCauseTable(const EvalmapResult& r) {
  for (const EvalmapSetting& needed : CauseSeparationSettings()) {
    bool found = false;
    for (const EvalmapSetting& have : r.settings)
      found |= have.poses == needed.poses && have.landmarks == needed.landmarks;
    if (!found) return "";
  }
  std::vector<std::string> backends;
  for (const DensemapResult& b : r.backends)
    if (std::find(backends.begin(), backends.end(), b.backend) == backends.end())
      backends.push_back(b.backend);
  std::ostringstream s;
  char line[512];
  s << "\n## Where the map error comes from (accuracy median, m; completeness in brackets)\n\n"
       "A = VO poses + VO landmark depth (the real pipeline), B = GT poses + VO landmark depth "
       "(in metres: each keyframe's median GT / VO ratio at its landmarks takes out the VO's "
       "scale and drift), C = GT poses + GT depth at the VO's landmark pixels. From poses = A - B; "
       "from landmark depth = B - C; from the densifier = C - C(backend gt), the ideal densifier "
       "on the same pixels and trusted region; C(gt) itself is the floor of the evaluation (GT "
       "noise, colour/depth registration, voxels).\n\n"
       "| min confidence | backend | A | B | C | from poses | from landmark depth "
       "| from densifier |\n"
       "|---|---|---|---|---|---|---|---|\n";
  for (double t : RunThresholds(r)) {
    const DensemapResult* ideal = FindRun(r, "gt", PoseSource::kGt, LandmarkDepth::kGt, t);
    for (const std::string& backend : backends) {
      const DensemapResult* a = FindRun(r, backend, PoseSource::kVo, LandmarkDepth::kVo, t);
      const DensemapResult* b = FindRun(r, backend, PoseSource::kGt, LandmarkDepth::kVo, t);
      const DensemapResult* c = FindRun(r, backend, PoseSource::kGt, LandmarkDepth::kGt, t);
      const auto cell = [](const DensemapResult* x) -> std::string {
        if (!x) return "failed";
        char t[64];
        std::snprintf(t, sizeof(t), "%.4f (%.1f %%)", x->map_accuracy->median_m,
                      100 * x->map_accuracy->completeness);
        return t;
      };
      const auto diff = [](const DensemapResult* x, const DensemapResult* y) -> std::string {
        if (!x || !y) return "-";
        char t[32];
        std::snprintf(t, sizeof(t), "%+.4f", x->map_accuracy->median_m - y->map_accuracy->median_m);
        return t;
      };
      std::snprintf(line, sizeof(line), "| %g | %s | %s | %s | %s | %s | %s | %s |\n", t,
                    backend.c_str(), cell(a).c_str(), cell(b).c_str(), cell(c).c_str(),
                    diff(a, b).c_str(), diff(b, c).c_str(),
                    backend == "gt" ? "0 (the reference)" : diff(c, ideal).c_str());
      s << line;
    }
  }
  return s.str();
}

}  // namespace

std::string FormatEvalmapReport(const EvalmapResult& r, const DensemapConfig& config) {
  std::ostringstream s;
  char line[512];
  s << "# s2d evalmap\n\n";
  s << "| item | value |\n|---|---|\n";
  s << "| sequence | " << r.sequence << " |\n";
  std::snprintf(line, sizeof(line),
                "| VO (run once, shared by every backend) | %d frames, %d tracked, %d lost, %d "
                "initialising, %d Track calls, %.2f s |\n",
                r.frames, r.tracked, r.lost, r.initializing, r.vo_track_calls, r.vo_wall_s);
  s << line;
  s << "| keyframes given to every backend | " << r.keyframes << " |\n";
  s << "| fusion | " << config.mapping.fusion << " (voxel " << config.mapping.voxel_size_m << " m";
  if (config.mapping.fusion == "tsdf")
    s << ", truncation " << config.mapping.truncation_m << " m, surface kept where "
      << config.mapping.min_keyframes << " keyframes agree within "
      << config.mapping.consistency_tolerance_m << " m";
  s << ") |\n";
  const std::string perturbation = PerturbationText(config);
  if (!perturbation.empty())
    s << "| ground-truth landmark depth (landmark_depth gt) |" << perturbation << " |\n";
  if (!r.backends.empty() && r.backends.front().ate) {
    std::snprintf(line, sizeof(line), "| ATE (Sim(3), RMSE) | %.4f m |\n",
                  r.backends.front().ate->ate_sim3_rmse);
    s << line;
  }
  s << "\n## Per backend (same keyframes)\n\n"
       "| poses | landmark depth | min confidence | backend | keyframes densified | map points | "
       "accuracy median (m) | mean (m) | p90 (m) "
       "| completeness (GT within "
    << config.completeness_threshold_m
    << " m) | precision (map within it) | depth MAE in trusted region (m) "
       "| densify ms/keyframe (CPU) | mapping ms/keyframe (CPU) |\n"
       "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const DensemapResult& b : r.backends) {
    std::snprintf(
        line, sizeof(line),
        "| %s | %s | %g | %s | %d | %zu | %.4f | %.4f | %.4f | %.1f %% | %.1f %% | %.4f | "
        "%.1f (%.1f) | %.1f (%.1f) |\n",
        Name(b.poses), Name(b.landmarks), b.min_confidence, b.backend.c_str(),
        b.densified_keyframes, b.map_points, b.map_accuracy->median_m, b.map_accuracy->mean_m,
        b.map_accuracy->p90_m, 100 * b.map_accuracy->completeness, 100 * b.map_accuracy->precision,
        b.densify_mae_m, MsPerCall(b.stages, "densify"), MsPerCall(b.stages, "densify", true),
        MsPerCall(b.stages, "mapping"), MsPerCall(b.stages, "mapping", true));
    s << line;
  }
  for (const std::string& f : r.failures) s << "\nfailed: " << f << "\n";
  s << FormatCauseTable(r);
  if (!r.curve_path.empty() || RunThresholds(r).size() > 1)
    s << "\nAccuracy against completeness as min_confidence rises: " << kConfidenceCurveFile
      << " (the trusted region is the samples' convex hull where the confidence is at least "
         "min_confidence).\n";
  s << "\n## VO stages (the single pass)\n\n| stage | total s | calls | ms per call | CPU ms per call |\n|---|---|---|---|---|\n";
  for (const StageTime& st : r.vo_stages) {
    std::snprintf(line, sizeof(line), "| %s | %.2f | %d | %.1f | %.1f |\n", st.name.c_str(),
                  st.total_ms / 1000, st.calls, st.calls ? st.total_ms / st.calls : 0,
                  st.calls ? st.cpu_ms / st.calls : 0);
    s << line;
  }
  s << "\nAccuracy: distance of each map point to the ground-truth surface (GT depth + poses, "
       "every "
    << config.gt_frame_step
    << "-th frame) after aligning the VO map to GT; completeness: fraction of GT points with a "
       "map point within the threshold. Times are per densified keyframe, densification run "
       "after VO on one thread (no competition with tracking); CPU: that thread's CPU time "
       "(LibTorch's extra intra-op threads not included). Per-backend maps and reports: "
       "<backend>/.\n";
  return s.str();
}

void WriteConfidenceCurve(const EvalmapResult& r, const std::string& path) {
  const std::vector<double> thresholds = RunThresholds(r);
  std::vector<PlotSeries> series;
  std::vector<std::string> seen;  // one curve per backend and setting
  for (const DensemapResult& b : r.backends) {
    // A, B, C as in the cause table.
    const char* setting = b.poses == PoseSource::kVo
                              ? (b.landmarks == LandmarkDepth::kVo ? "A" : "VO poses, GT depth")
                              : (b.landmarks == LandmarkDepth::kVo ? "B" : "C");
    const std::string label = b.backend + " " + setting;
    if (std::find(seen.begin(), seen.end(), label) != seen.end()) continue;
    seen.push_back(label);
    PlotSeries curve;
    curve.label = label;
    for (double t : thresholds) {
      const DensemapResult* run = FindRun(r, b.backend, b.poses, b.landmarks, t);
      if (!run || !run->map_accuracy) continue;
      curve.x.push_back(100 * run->map_accuracy->completeness);
      curve.y.push_back(run->map_accuracy->median_m);
    }
    series.push_back(curve);
  }
  std::string values;
  for (double t : thresholds) {
    char v[32];
    std::snprintf(v, sizeof(v), "%s%g", values.empty() ? "" : ", ", t);
    values += v;
  }
  PlotOptions options;
  options.title = "map accuracy vs completeness, min_confidence " + values;
  options.x_label = "completeness (% of GT points covered)";
  options.y_label = "accuracy median (m)";
  WritePlot(path, series, options);
}

std::string FormatReport(const DensemapResult& r, const DensemapConfig& config) {
  std::ostringstream s;
  char line[256];
  s << "# s2d densemap report\n\n";
  s << "| item | value |\n|---|---|\n";
  s << "| sequence | " << r.sequence << " |\n";
  s << "| densify backend | " << r.backend << " |\n";
  s << "| poses for stitching | " << Name(r.poses)
    << (r.poses == PoseSource::kVo && config.restitch_final_poses ? " (final BA-refined keyframe poses)" : "")
    << " |\n";
  s << "| landmark depth | "
    << (r.landmarks == LandmarkDepth::kVo ? "vo (triangulated)"
                                          : "gt (GT depth at the VO landmark pixels)")
    << (r.landmarks == LandmarkDepth::kGt ? PerturbationText(config) : "") << " |\n";
  s << "| scale | " << r.scale_source << " |\n";
  s << "| frames | " << r.frames << " |\n";
  s << "| tracked / lost / initialising | " << r.tracked << " / " << r.lost << " / "
    << r.initializing << " |\n";
  s << "| keyframes (densified) | " << r.keyframes << " (" << r.densified_keyframes << ") |\n";
  s << "| sparse samples beyond max_depth_m (dropped) | " << r.far_samples_dropped << " |\n";
  s << "| isolated young landmarks (not densified) | " << r.isolated_landmarks_dropped << " |\n";
  if (r.low_parallax_landmarks_dropped > 0)
    s << "| low-parallax landmarks (not densified) | " << r.low_parallax_landmarks_dropped
      << " |\n";
  s << "| map points | " << r.map_points << " (voxel " << config.mapping.voxel_size_m << " m, "
    << config.mapping.fusion << " fusion) |\n";
  if (!r.mesh_path.empty()) s << "| mesh | " << r.mesh_triangles << " triangles (mesh.ply) |\n";
  if (r.shared_vo_pass) {
    std::snprintf(line, sizeof(line),
                  "| wall time | %.2f s densify + mapping of the kept keyframes (VO ran once for "
                  "every backend of s2d evalmap: %.2f s) |\n",
                  r.wall_s, r.vo_wall_s);
  } else {
    std::snprintf(line, sizeof(line), "| wall time | %.2f s (%.1f input frames/s) |\n", r.wall_s,
                  r.frames_per_second);
    s << line;
    std::snprintf(line, sizeof(line),
                  "| CPU time | %.2f s all threads, %.2f s tracking (%.1f ms/frame); 2-core bound "
                  "%.1f input frames/s |\n",
                  r.cpu_s, r.tracking_cpu_s, r.frames ? 1000 * r.tracking_cpu_s / r.frames : 0.0,
                  r.two_core_bound_fps);
  }
  s << line;
  if (r.ate) {
    std::snprintf(line, sizeof(line),
                  "| ATE (Sim(3) / SE(3) aligned, RMSE) | %.4f m / %.4f m over %zu poses, scale %.4f |\n",
                  r.ate->ate_sim3_rmse, r.ate->ate_se3_rmse, r.ate->matched_poses, r.ate->sim3_scale);
    s << line;
  }
  if (r.map_accuracy) {
    const MapAccuracy& a = *r.map_accuracy;
    std::snprintf(line, sizeof(line),
                  "| map accuracy (to GT surface) | median %.4f m, mean %.4f m, p90 %.4f m |\n",
                  a.median_m, a.mean_m, a.p90_m);
    s << line;
    std::snprintf(line, sizeof(line), "| map completeness | %.1f %% of %zu GT points within %.2f m |\n",
                  100 * a.completeness, a.gt_points, a.threshold_m);
    s << line;
    std::snprintf(line, sizeof(line),
                  "| map precision | %.1f %% of the map points within %.2f m of the GT surface |\n",
                  100 * a.precision, a.threshold_m);
    s << line;
    if (r.mesh_accuracy) {
      const MapAccuracy& m = *r.mesh_accuracy;
      std::snprintf(line, sizeof(line),
                    "| mesh accuracy (its vertices) | median %.4f m, mean %.4f m, p90 %.4f m; "
                    "completeness %.1f %%, precision %.1f %% |\n",
                    m.median_m, m.mean_m, m.p90_m, 100 * m.completeness, 100 * m.precision);
      s << line;
    }
    std::snprintf(line, sizeof(line), "| densified depth MAE in trusted region | %.4f m |\n",
                  r.densify_mae_m);
    s << line;
    std::snprintf(line, sizeof(line),
                  "| map alignment | rotation + translation from keyframe poses, scale %.4f "
                  "(GT m per map unit, from GT depth at the landmarks) |\n",
                  r.map_scale);
    s << line;
  }
  s << "\n## Time per stage\n\n| stage | total s | calls | ms per call | CPU ms per call |\n|---|---|---|---|---|\n";
  for (const StageTime& st : r.stages) {
    std::snprintf(line, sizeof(line), "| %s | %.2f | %d | %.1f | %.1f |\n", st.name.c_str(),
                  st.total_ms / 1000, st.calls, st.calls ? st.total_ms / st.calls : 0,
                  st.calls ? st.cpu_ms / st.calls : 0);
    s << line;
  }
  if (r.shared_vo_pass)
    s << "\nVO ran once (s2d evalmap); this backend densified and mapped its kept keyframes on "
         "one thread after it. The map";
  else
    s << "\nVO runs on the calling thread; sparse depth, densification and mapping run on one "
         "worker thread fed through a bounded queue (tracking blocks when it is full, no keyframe "
         "is dropped). The map";
  s << " is re-fused at the end with the keyframe poses after local bundle "
       "adjustment. CPU ms: CPU time of the thread that ran the stage (wall minus waiting for a "
       "core; LibTorch's extra intra-op threads not included).\n\nFiles: map.ply, mesh.ply "
       "(mapping.mesh or tsdf fusion), trajectory.txt (TUM), map_views.png, keyframes/, "
       "written as one unit; manifest.txt, written last, lists them.\n";
  return s.str();
}

}  // namespace s2d::app
