// End-to-end: synthetic sequence -> VO -> sparse -> densify -> map, against GT.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include "densemap_internal.h"
#include "densemap_pipeline.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/synthetic.h"
#include "s2d/mapping/dense_map.h"
#include "testing/testing.h"

namespace s2d::app {
namespace {

namespace fs = std::filesystem;

class Densemap : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(testing::MakeTempDir());
    SynthConfig synth;
    synth.seed = 1;  // the default scene; VO tracks it at full resolution
    synth.num_frames = 45;
    WriteSyntheticSequence(synth, *dir_ + "/seq");
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static DensemapConfig Config(const std::string& backend, const std::string& poses) {
    DensemapConfig c;
    c.backend = backend;
    c.pose_source = poses;
    c.preview_every = 3;
    c.gt_frame_step = 3;
    c.mapping.pixel_stride = 1;
    c.mapping.voxel_size_m = 0.02;
    return c;
  }
  static std::string Seq() { return *dir_ + "/seq"; }
  static std::string Out(const std::string& name) { return *dir_ + "/" + name; }
  static std::string* dir_;
};
std::string* Densemap::dir_ = nullptr;

TEST_F(Densemap, GroundTruthDepthAndPosesGiveAMapWithinOneCentimetre) {
  const DensemapResult r = RunDensemap(Seq(), Out("gt_gt"), Config("gt", "gt"), false);
  EXPECT_EQ(r.frames, 45);
  EXPECT_GE(r.densified_keyframes, 3);
  ASSERT_TRUE(r.map_accuracy.has_value());
  EXPECT_LE(r.map_accuracy->median_m, 0.01);
  EXPECT_LE(r.map_accuracy->mean_m, 0.01);
  EXPECT_GT(r.map_accuracy->completeness, 0.3);
  EXPECT_LT(r.densify_mae_m, 1e-6);
}

// A shorter mapping range maps less of the room, measured against the same
// ground truth: the GT map keeps its own range (gt_max_depth_m).
TEST_F(Densemap, MappingRangeLeavesTheGroundTruthMapAlone) {
  const DensemapResult full = RunDensemap(Seq(), Out("range_full"), Config("gt", "gt"), false);
  DensemapConfig c = Config("gt", "gt");
  c.mapping.max_depth_m = 2.5;
  const DensemapResult near = RunDensemap(Seq(), Out("range_near"), c, false);
  ASSERT_TRUE(full.map_accuracy.has_value() && near.map_accuracy.has_value());
  EXPECT_EQ(near.map_accuracy->gt_points, full.map_accuracy->gt_points);
  EXPECT_LT(near.map_accuracy->map_points, full.map_accuracy->map_points * 9 / 10);
  EXPECT_LT(near.map_accuracy->completeness, full.map_accuracy->completeness);
  c.gt_max_depth_m = 2.5;
  const DensemapResult near_gt = RunDensemap(Seq(), Out("range_near_gt"), c, false);
  ASSERT_TRUE(near_gt.map_accuracy.has_value());
  EXPECT_LT(near_gt.map_accuracy->gt_points, full.map_accuracy->gt_points);
}

TEST_F(Densemap, GroundTruthDepthWithVoPosesIsBoundedByVoError) {
  const DensemapResult r = RunDensemap(Seq(), Out("gt_vo"), Config("gt", "vo"), false);
  ASSERT_GE(r.tracked, 15);  // VO initialisation may take a third of this short clip
  ASSERT_GE(r.densified_keyframes, 2);
  ASSERT_TRUE(r.ate.has_value());
  EXPECT_LT(r.ate->ate_sim3_rmse, 0.1);
  ASSERT_TRUE(r.map_accuracy.has_value());
  // Bounded by the VO's pose and scale error (measured 0.3 to 16 cm with the
  // VO versions of 12 Dec); the 1 cm check above isolates the mapping chain.
  EXPECT_LE(r.map_accuracy->median_m, 0.25);
  EXPECT_GT(r.map_accuracy->completeness, 0.3);
  std::printf("gt depth + VO poses: ATE %.4f m, map median %.4f m mean %.4f m, completeness %.3f\n",
              r.ate->ate_sim3_rmse, r.map_accuracy->median_m, r.map_accuracy->mean_m,
              r.map_accuracy->completeness);
}

TEST_F(Densemap, ClassicalFillWritesEveryOutputAndIsBounded) {
  const std::string out = Out("delaunay");
  const DensemapResult r = RunDensemap(Seq(), out, Config("delaunay", "vo"), false);
  ASSERT_TRUE(r.map_accuracy.has_value());
  EXPECT_LE(r.map_accuracy->median_m, 0.4);
  EXPECT_GT(r.map_points, 1000u);
  const PointCloud map = ReadPly(out + "/map.ply");
  EXPECT_EQ(map.size(), r.map_points);
  EXPECT_TRUE(map.HasColors());
  EXPECT_TRUE(FileExists(out + "/trajectory.txt"));
  EXPECT_TRUE(FileExists(out + "/map_views.png"));
  const std::string report = ReadTextFile(out + "/report.md");
  // CPU accounting: the tracking thread is part of the process.
  EXPECT_GT(r.tracking_cpu_s, 0);
  EXPECT_LE(r.tracking_cpu_s, r.cpu_s);
  EXPECT_GT(r.two_core_bound_fps, 0);
  EXPECT_LE(r.two_core_bound_fps, 2 * r.frames / r.cpu_s + 1e-9);  // 2 cores at best
  for (const char* item : {"frames", "keyframes", "lost", "map points", "ATE", "map accuracy",
                           "densify", "mapping", "CPU time", "CPU ms per call"}) {
    EXPECT_NE(report.find(item), std::string::npos) << item;
  }
  int previews = 0;
  for (const auto& name : ListDirectory(out + "/keyframes")) previews += name.find("_trusted.png") != std::string::npos;
  EXPECT_GE(previews, 1);
  std::printf("delaunay: map median %.4f m mean %.4f m, completeness %.3f, depth MAE %.4f m\n",
              r.map_accuracy->median_m, r.map_accuracy->mean_m, r.map_accuracy->completeness,
              r.densify_mae_m);
}

TEST_F(Densemap, ShippedCnnModelIsBoundedAndReported) {
  DensemapConfig c = Config("cnn", "vo");
  if (!FileExists(ResolveModelPath(c.model_path))) {
    GTEST_SKIP() << "shipped model " << c.model_path << " not present in this checkout";
  }
  c.max_frames = 30;
  const DensemapResult r = RunDensemap(Seq(), Out("cnn"), c, false);
  ASSERT_TRUE(r.map_accuracy.has_value());
  EXPECT_LE(r.map_accuracy->median_m, 0.3);
  std::printf("cnn: map median %.4f m mean %.4f m, completeness %.3f, depth MAE %.4f m\n",
              r.map_accuracy->median_m, r.map_accuracy->mean_m, r.map_accuracy->completeness,
              r.densify_mae_m);
}

// The README's demo table: `s2d densemap` with no arguments (the default
// config, the 300-frame default room, the shipped CNN). The margins are a few
// percent of the README's numbers, so a change that breaks the claim fails here.
TEST_F(Densemap, DefaultRunMatchesTheReadmeTable) {
  const DensemapConfig c;
  if (!FileExists(ResolveModelPath(c.model_path))) {
    GTEST_SKIP() << "shipped model " << c.model_path << " not present in this checkout";
  }
  const std::string out = Out("default_run");
  const std::string seq = EnsureDefaultSequence(out + "/synthetic_sequence", c);
  const DensemapResult r = RunDensemap(seq, out, c, false);
  std::printf("default run: tracked %d lost %d initialising %d, map median %.4f m, "
              "completeness %.3f\n",
              r.tracked, r.lost, r.initializing, r.map_accuracy->median_m,
              r.map_accuracy->completeness);
  EXPECT_EQ(r.frames, 300);
  EXPECT_EQ(r.lost, 0);
  EXPECT_EQ(r.initializing, 0);
  ASSERT_TRUE(r.map_accuracy.has_value());
  EXPECT_NEAR(r.map_accuracy->median_m, 0.054, 0.003);     // README: 0.054 m
  EXPECT_NEAR(r.map_accuracy->completeness, 0.670, 0.02);  // README: 67.0 %
  // The mesh beside the points map (README: its vertices 0.048 m, 41.8 %).
  ASSERT_TRUE(r.mesh_accuracy.has_value());
  EXPECT_FALSE(r.mesh_path.empty());
  EXPECT_NEAR(r.mesh_accuracy->median_m, 0.048, 0.004);
  EXPECT_NEAR(r.mesh_accuracy->completeness, 0.42, 0.03);
}

TEST_F(Densemap, EvalmapRunsVoOnceAndGroundTruthDepthBeatsTheClassicalFills) {
  DensemapConfig c = Config("gt", "gt");  // GT poses: the map error is the densifier's alone
  c.preview_every = 0;
  const std::vector<std::string> backends = {"gt", "nearest", "delaunay", "ipbasic", "bilateral"};
  const std::string out = Out("evalmap");
  const EvalmapResult r = RunEvalmap(Seq(), out, c, backends, false);
  EXPECT_TRUE(r.failures.empty()) << r.failures.front();
  EXPECT_EQ(r.frames, 45);
  EXPECT_EQ(r.vo_track_calls, r.frames);  // one VO pass, not one per backend
  ASSERT_EQ(r.backends.size(), backends.size());
  ASSERT_GE(r.keyframes, 3);
  const DensemapResult& gt = r.backends[0];
  ASSERT_EQ(gt.backend, "gt");
  const std::string trajectory = ReadTextFile(out + "/gt/trajectory.txt");
  for (size_t i = 0; i < backends.size(); ++i) {
    const DensemapResult& b = r.backends[i];
    SCOPED_TRACE(b.backend);
    EXPECT_EQ(b.backend, backends[i]);
    EXPECT_TRUE(b.shared_vo_pass);
    // The same keyframes and trajectory for every backend.
    EXPECT_EQ(b.keyframes, r.keyframes);
    EXPECT_EQ(b.densified_keyframes, gt.densified_keyframes);
    EXPECT_EQ(ReadTextFile(out + "/" + b.backend + "/trajectory.txt"), trajectory);
    ASSERT_TRUE(b.map_accuracy.has_value());
    int densify_calls = 0;
    for (const StageTime& s : b.stages) {
      EXPECT_EQ(s.name.find("vo"), std::string::npos) << s.name;  // no VO inside a backend
      if (s.name == "densify") densify_calls = s.calls;
    }
    EXPECT_EQ(densify_calls, b.densified_keyframes);
    EXPECT_TRUE(FileExists(out + "/" + b.backend + "/map.ply"));
    if (i > 0) {
      // The ideal densifier is more accurate than every classical fill.
      EXPECT_LT(gt.map_accuracy->mean_m, b.map_accuracy->mean_m);
      EXPECT_LT(gt.densify_mae_m, b.densify_mae_m);
    }
    std::printf("evalmap %-9s: median %.4f m mean %.4f m, completeness %.3f, depth MAE %.4f m\n",
                b.backend.c_str(), b.map_accuracy->median_m, b.map_accuracy->mean_m,
                b.map_accuracy->completeness, b.densify_mae_m);
  }
  EXPECT_LE(gt.map_accuracy->median_m, 0.01);
  const std::string report = ReadTextFile(out + "/report.md");
  for (const std::string& b : backends) EXPECT_NE(report.find("| " + b + " |"), std::string::npos) << b;
  EXPECT_NE(report.find("run once"), std::string::npos);
}

TEST_F(Densemap, EvalmapWithVoPosesSharesOneTrajectory) {
  DensemapConfig c = Config("gt", "vo");
  c.preview_every = 0;
  c.max_frames = 30;
  c.model_path = Out("no_such_model.s2dm");  // the cnn backend fails; the others still run
  const EvalmapResult r = RunEvalmap(Seq(), Out("evalmap_vo"), c, {"gt", "cnn", "nearest"}, false);
  ASSERT_EQ(r.backends.size(), 2u);
  ASSERT_EQ(r.failures.size(), 1u);
  EXPECT_NE(r.failures[0].find("no_such_model.s2dm"), std::string::npos) << r.failures[0];
  EXPECT_NE(ReadTextFile(r.report_path).find("failed: cnn"), std::string::npos);
  EXPECT_EQ(r.backends[1].backend, "nearest");
  EXPECT_EQ(r.vo_track_calls, 30);
  EXPECT_EQ(r.backends[0].ate->ate_sim3_rmse, r.backends[1].ate->ate_sim3_rmse);
  EXPECT_EQ(r.backends[0].map_scale, r.backends[1].map_scale);  // same keyframes, same alignment
  EXPECT_LE(r.backends[0].map_accuracy->median_m, 0.25);  // bounded by VO error, as above
}

TEST_F(Densemap, EvalmapTradesCompletenessForAccuracyAsMinConfidenceRises) {
  DensemapConfig c = Config("gt", "vo");
  c.preview_every = 0;
  c.max_frames = 30;
  const std::string out = Out("evalmap_confidence");
  const std::vector<EvalmapSetting> settings =
      WithMinConfidences({{PoseSource::kGt, LandmarkDepth::kGt}}, {0, 0.6});
  ASSERT_EQ(settings.size(), 2u);
  const EvalmapResult r = RunEvalmap(Seq(), out, c, {"delaunay"}, false, settings);
  ASSERT_TRUE(r.failures.empty()) << r.failures.front();
  ASSERT_EQ(r.backends.size(), 2u);
  const DensemapResult& all = r.backends[0];
  const DensemapResult& confident = r.backends[1];
  EXPECT_EQ(all.min_confidence, 0);
  EXPECT_EQ(confident.min_confidence, 0.6);
  // The trusted region shrinks to where the samples are near and agree: fewer
  // points, less of the room covered, and those points closer to the surface.
  EXPECT_LT(confident.map_points, 0.9 * all.map_points);
  EXPECT_LT(confident.map_accuracy->completeness, all.map_accuracy->completeness);
  EXPECT_LT(confident.map_accuracy->median_m, 0.9 * all.map_accuracy->median_m)
      << confident.map_accuracy->median_m << " vs " << all.map_accuracy->median_m;
  EXPECT_TRUE(FileExists(out + "/gt_poses_gt_landmarks_min_confidence_0.6/delaunay/map.ply"));
  EXPECT_EQ(r.curve_path, JoinPath(out, kConfidenceCurveFile));
  EXPECT_TRUE(FileExists(r.curve_path));
  const std::string report = ReadTextFile(r.report_path);
  EXPECT_NE(report.find("| gt | gt | 0.6 | delaunay |"), std::string::npos) << report;
}

TEST_F(Densemap, EvalmapSeparatesPoseLandmarkAndDensifierError) {
  DensemapConfig c = Config("gt", "vo");
  c.preview_every = 0;
  c.max_frames = 30;
  const std::string out = Out("evalmap_causes");
  const EvalmapResult r =
      RunEvalmap(Seq(), out, c, {"gt", "delaunay"}, false, CauseSeparationSettings());
  ASSERT_TRUE(r.failures.empty()) << r.failures.front();
  EXPECT_EQ(r.vo_track_calls, 30);  // one VO pass for all six runs
  ASSERT_EQ(r.backends.size(), 6u);
  const auto run = [&](const std::string& backend, PoseSource poses, LandmarkDepth landmarks) {
    for (const DensemapResult& b : r.backends)
      if (b.backend == backend && b.poses == poses && b.landmarks == landmarks) return b;
    ADD_FAILURE() << "no run " << backend;
    return DensemapResult();
  };
  const DensemapResult ideal = run("gt", PoseSource::kGt, LandmarkDepth::kGt);
  const DensemapResult vo_landmarks = run("delaunay", PoseSource::kGt, LandmarkDepth::kVo);
  const DensemapResult gt_landmarks = run("delaunay", PoseSource::kGt, LandmarkDepth::kGt);
  const DensemapResult real = run("delaunay", PoseSource::kVo, LandmarkDepth::kVo);
  // Same pixels, true depth: the same keyframes are densified, and the fill of
  // true samples is closer to the true depth than the fill of triangulated ones.
  EXPECT_EQ(gt_landmarks.densified_keyframes, vo_landmarks.densified_keyframes);
  EXPECT_LT(gt_landmarks.densify_mae_m, vo_landmarks.densify_mae_m);
  EXPECT_LE(ideal.map_accuracy->median_m, 0.01);
  EXPECT_LT(ideal.densify_mae_m, 1e-6);
  // Error only grows from the ideal towards the real pipeline (small slack:
  // the medians of different point sets).
  EXPECT_LE(ideal.map_accuracy->median_m, gt_landmarks.map_accuracy->median_m + 0.002);
  EXPECT_LE(gt_landmarks.map_accuracy->median_m, real.map_accuracy->median_m + 0.002);
  EXPECT_TRUE(FileExists(out + "/gt_poses_gt_landmarks/delaunay/map.ply"));
  EXPECT_TRUE(FileExists(out + "/vo_poses_vo_landmarks/gt/map.ply"));
  const std::string report = ReadTextFile(r.report_path);
  EXPECT_NE(report.find("Where the map error comes from"), std::string::npos);
  EXPECT_NE(report.find("| delaunay | "), std::string::npos);
  EXPECT_NE(report.find("0 (the reference)"), std::string::npos);
  std::printf("causes (delaunay): A %.4f, B %.4f, C %.4f, C(gt) %.4f m; depth MAE B %.4f, C %.4f m\n",
              real.map_accuracy->median_m, vo_landmarks.map_accuracy->median_m,
              gt_landmarks.map_accuracy->median_m, ideal.map_accuracy->median_m,
              vo_landmarks.densify_mae_m, gt_landmarks.densify_mae_m);
}

TEST_F(Densemap, LandmarkDepthAndPoseSourceAreChecked) {
  DensemapConfig c = Config("delaunay", "vo");
  c.landmark_depth = "true";
  try {
    c.Check();
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("landmark_depth"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ParsePoseSource("GT"), Error);
  EXPECT_EQ(ParsePoseSource("gt"), PoseSource::kGt);
  EXPECT_EQ(ParseLandmarkDepth("vo"), LandmarkDepth::kVo);
}

TEST_F(Densemap, TsdfFusionWritesAMesh) {
  DensemapConfig c = Config("gt", "gt");
  c.preview_every = 0;
  c.max_frames = 30;
  c.mapping.fusion = "tsdf";
  const DensemapResult r = RunDensemap(Seq(), Out("tsdf"), c, false);
  ASSERT_TRUE(r.map_accuracy.has_value());
  EXPECT_LE(r.map_accuracy->median_m, 0.01);
  EXPECT_GT(r.mesh_triangles, 1000u);
  const TriangleMesh mesh = ReadMeshPly(r.mesh_path);
  EXPECT_EQ(mesh.triangles.size(), r.mesh_triangles);
  EXPECT_NE(ReadTextFile(r.report_path).find("tsdf fusion"), std::string::npos);
}

TEST_F(Densemap, SamplesBeyondTheMapDepthRangeAreNotDensified) {
  DensemapConfig c = Config("nearest", "gt");
  c.preview_every = 0;
  c.max_frames = 30;
  c.mapping.max_depth_m = 2.0;  // the synthetic room is deeper than this
  const DensemapResult r = RunDensemap(Seq(), Out("far_samples"), c, false);
  EXPECT_GT(r.far_samples_dropped, 0);
  EXPECT_NE(ReadTextFile(r.report_path).find("beyond max_depth_m (dropped) | " +
                                             std::to_string(r.far_samples_dropped)),
            std::string::npos);
}

// A keyframe 2 m from a wall of young landmarks, with lone wrong ones of each kind.
TEST(DensemapLandmarks, OnlyYoungIsolatedLandmarksAreNotDensified) {
  Keyframe kf;
  kf.world_from_cam.translation() = Eigen::Vector3d(0.5, 0, -2);  // looks along +z
  const auto add = [&](double u, double v, double depth, int num_keyframes, bool measured) {
    LandmarkObservation o;
    o.landmark_id = static_cast<int64_t>(kf.landmarks.size());
    o.pixel = Eigen::Vector2d(u, v);
    o.num_keyframes = num_keyframes;
    o.from_measured_depth = measured;
    // Any ray will do: the filter judges pixels and depths in the camera.
    o.point_in_world = kf.world_from_cam * Eigen::Vector3d(0.001 * u, 0.001 * v, depth);
    kf.landmarks.push_back(o);
    return o.landmark_id;
  };
  for (int v = 10; v < 200; v += 20)
    for (int u = 10; u < 300; u += 20) add(u, v, 2.0, 2, false);
  const int64_t young = add(105, 105, 4.0, 2, false);
  const int64_t seen_often = add(145, 65, 4.0, 5, false);
  const int64_t measured = add(65, 145, 0.8, 1, true);
  const int64_t unknown = add(185, 25, 0.5, 0, false);
  const size_t n = kf.landmarks.size();

  DensemapConfig c;
  Keyframe off = kf;
  c.isolated_landmark_neighbours = 0;
  EXPECT_EQ(internal::DropIsolatedYoungLandmarks(&off, c), 0);
  EXPECT_EQ(off.landmarks.size(), n);

  c.isolated_landmark_neighbours = 6;
  EXPECT_EQ(internal::DropIsolatedYoungLandmarks(&kf, c), 1);
  ASSERT_EQ(kf.landmarks.size(), n - 1);
  const auto has = [&](int64_t id) {
    return std::any_of(kf.landmarks.begin(), kf.landmarks.end(),
                       [&](const LandmarkObservation& o) { return o.landmark_id == id; });
  };
  EXPECT_FALSE(has(young));
  EXPECT_TRUE(has(seen_often));
  EXPECT_TRUE(has(measured));
  EXPECT_TRUE(has(unknown));
  // Low parallax: measured depth stays whatever its parallax (0 here).
  Keyframe wide = kf;
  for (size_t k = 0; k < wide.landmarks.size(); ++k)
    wide.landmarks[k].parallax_deg = k % 2 ? 1.0 : 5.0;
  const size_t narrow = std::count_if(
      wide.landmarks.begin(), wide.landmarks.end(),
      [](const LandmarkObservation& o) { return o.parallax_deg < 2 && !o.from_measured_depth; });
  Keyframe unchanged = wide;
  EXPECT_EQ(internal::DropLowParallaxLandmarks(&unchanged, 0), 0);
  EXPECT_EQ(internal::DropLowParallaxLandmarks(&wide, 2.0), static_cast<int>(narrow));
  EXPECT_EQ(wide.landmarks.size(), kf.landmarks.size() - narrow);
  for (const LandmarkObservation& o : wide.landmarks)
    EXPECT_TRUE(o.parallax_deg >= 2 || o.from_measured_depth);
}

// The perturbation of ground-truth samples: the noise has the sigma asked
// for, the outliers their share and their 10-40 % band, the empty pixels stay
// empty, and a seed always gives the same image.
TEST(DensemapLandmarks, PerturbedSamplesHaveTheNoiseAndOutliersAskedFor) {
  cv::Mat truth(240, 320, CV_32F, cv::Scalar(0));
  for (int r = 0; r < truth.rows; r += 3)
    for (int c = 0; c < truth.cols; c += 3) truth.at<float>(r, c) = 1.0f + 0.01f * (c % 50);
  const auto ratios = [&](const cv::Mat& perturbed) {
    std::vector<double> out;
    for (int r = 0; r < truth.rows; ++r)
      for (int c = 0; c < truth.cols; ++c) {
        const float t = truth.at<float>(r, c), p = perturbed.at<float>(r, c);
        EXPECT_EQ(t > 0, p > 0) << "pixel " << r << "," << c;
        if (t > 0) out.push_back(p / t);
      }
    return out;
  };
  cv::Mat exact = truth.clone();
  internal::PerturbSamples(0, 0, 1, &exact);
  EXPECT_EQ(cv::norm(exact, truth, cv::NORM_INF), 0);

  cv::Mat noisy = truth.clone();
  internal::PerturbSamples(0.02, 0, 1, &noisy);
  double sum = 0, sum2 = 0;
  const std::vector<double> n = ratios(noisy);
  for (double x : n) sum += x - 1, sum2 += (x - 1) * (x - 1);
  EXPECT_NEAR(sum / n.size(), 0, 0.001);
  EXPECT_NEAR(std::sqrt(sum2 / n.size()), 0.02, 0.001);

  cv::Mat spiky = truth.clone();
  internal::PerturbSamples(0, 0.2, 1, &spiky);
  size_t off = 0, nearer = 0;
  for (double x : ratios(spiky)) {
    if (std::abs(x - 1) < 1e-6) continue;
    ++off;
    nearer += x < 1;
    EXPECT_GE(std::abs(x - 1), 0.1 - 1e-6);
    EXPECT_LE(std::abs(x - 1), 0.4 + 1e-6);
  }
  EXPECT_NEAR(static_cast<double>(off) / n.size(), 0.2, 0.02);
  EXPECT_NEAR(static_cast<double>(nearer) / off, 0.5, 0.05);

  cv::Mat again = truth.clone();
  internal::PerturbSamples(0, 0.2, 1, &again);
  EXPECT_EQ(cv::norm(again, spiky, cv::NORM_INF), 0);
  cv::Mat other_seed = truth.clone();
  internal::PerturbSamples(0, 0.2, 2, &other_seed);
  EXPECT_GT(cv::norm(other_seed, spiky, cv::NORM_INF), 0);

  DensemapConfig c;
  c.landmark_noise = -0.1;
  EXPECT_THROW(c.Check(), Error);
  c.landmark_noise = 0;
  c.landmark_outliers = 1.5;
  EXPECT_THROW(c.Check(), Error);
  // Never silently ignored: with the VO's landmarks only, no run would use it.
  c.landmark_outliers = 0.1;
  EXPECT_THROW(c.CheckPerturbationApplies(false), Error);
  EXPECT_NO_THROW(c.CheckPerturbationApplies(true));
  c.landmark_depth = "gt";
  EXPECT_NO_THROW(c.CheckPerturbationApplies(false));
}

TEST_F(Densemap, MissingModelIsAClearError) {
  DensemapConfig c = Config("cnn", "vo");
  c.model_path = Out("no_such_model.s2dm");
  try {
    RunDensemap(Seq(), Out("nomodel"), c, false);
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_model.s2dm"), std::string::npos) << e.what();
  }
}

TEST_F(Densemap, EmptyOrUnreadableSequencesGiveClearErrors) {
  const std::string empty = Out("empty_seq");
  MakeDirectories(empty);
  try {
    RunDensemap(empty, Out("o1"), Config("gt", "gt"), false);
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("empty_seq"), std::string::npos) << e.what();
  }
  EXPECT_THROW(RunDensemap(Out("does_not_exist"), Out("o2"), Config("gt", "gt"), false), Error);
}

// A run whose map ends up empty (here every point lies beyond max_depth_m)
// is an error, and the previous run's map.ply stays.
TEST_F(Densemap, EmptyMapIsAnErrorAndWritesNothing) {
  DensemapConfig c = Config("gt", "gt");
  c.mapping.max_depth_m = 0.2;  // the room is metres away
  c.evaluate = false;
  const std::string out = Out("empty_map");
  MakeDirectories(out);
  AtomicWriteText(out + "/map.ply", "previous map");
  try {
    RunDensemap(Seq(), out, c, false);
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("map is empty"), std::string::npos) << e.what();
  }
  EXPECT_EQ(ReadTextFile(out + "/map.ply"), "previous map");
  EXPECT_FALSE(FileExists(out + "/trajectory.txt"));
}

TEST_F(Densemap, ARunReplacesEveryFileOfTheEarlierRunAsOneUnit) {
  const std::string out = Out("two_runs");
  // The earlier run: tsdf fusion (mesh.ply), previews of every 3rd keyframe.
  DensemapConfig c = Config("gt", "gt");
  c.max_frames = 30;
  c.mapping.fusion = "tsdf";
  const DensemapResult first = RunDensemap(Seq(), out, c, false);
  ASSERT_FALSE(first.mesh_path.empty());
  ASSERT_TRUE(FileExists(out + "/mesh.ply"));
  // map_views.png shows the mesh below the points.
  EXPECT_EQ(cv::imread(first.views_path).rows, 2 * MapViewOptions{}.height);
  // Leftovers of a killed run: a staging folder and a temporary PLY of a pid
  // that no longer runs, and a file that is not an output.
  const pid_t child = fork();
  if (child == 0) _exit(0);
  waitpid(child, nullptr, 0);
  const std::string pid = std::to_string(child);
  MakeDirectories(out + "/.manifest.tmp" + pid + "_0/keyframes");
  AtomicWriteText(out + "/.manifest.tmp" + pid + "_0/map.ply", "half");
  AtomicWriteText(out + "/map.tmp" + pid + "_3.ply", "");
  AtomicWriteText(out + "/notes.txt", "mine");
  // The new run: points fusion without a mesh, no previews.
  c.mapping.fusion = "points";
  c.mapping.mesh = false;
  c.preview_every = 0;
  const DensemapResult second = RunDensemap(Seq(), out, c, false);
  EXPECT_TRUE(second.mesh_path.empty());
  EXPECT_EQ(ListDirectory(out), (std::vector<std::string>{"manifest.txt", "map.ply", "map_views.png",
                                                          "notes.txt", "report.md", "trajectory.txt"}));
  EXPECT_EQ(ReadPly(second.map_path).size(), second.map_points);
  EXPECT_EQ(cv::imread(second.views_path).rows, MapViewOptions{}.height);
  const std::string manifest = ReadTextFile(out + "/manifest.txt");
  EXPECT_NE(manifest.find("\nmap.ply\nmap_views.png\nreport.md\ntrajectory.txt\n"), std::string::npos)
      << manifest;
}

TEST_F(Densemap, RunInterruptedMidwayLeavesNoHalfWrittenMap) {
  // A copy of the sequence whose frame 30 is corrupt: the run stops there.
  const std::string broken = Out("broken_seq");
  fs::copy(Seq(), broken, fs::copy_options::recursive);
  std::vector<std::string> rgb = ListDirectory(broken + "/rgb");
  ASSERT_GT(rgb.size(), 30u);
  {
    std::ofstream f(broken + "/rgb/" + rgb[30], std::ios::binary | std::ios::trunc);
    f << "not a png";
  }
  const std::string out = Out("interrupted");
  MakeDirectories(out);
  AtomicWriteText(out + "/map.ply", "previous map");
  EXPECT_THROW(RunDensemap(broken, out, Config("gt", "gt"), false), Error);
  EXPECT_EQ(ReadTextFile(out + "/map.ply"), "previous map");
  for (const auto& name : ListDirectory(out)) EXPECT_EQ(name.find(".tmp"), std::string::npos) << name;
}

}  // namespace
}  // namespace s2d::app
