// Dataset readers on the real sample data in ../shared/data, plus small
// folders built in a temp dir for layouts (and broken inputs) the data lacks.
#include <H5Cpp.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "s2d/core/dataset.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/frame_readers.h"
#include "s2d/core/image_io.h"
#include "testing/testing.h"

namespace fs = std::filesystem;

namespace s2d {
namespace {

using testing::MakeTempDir;
using testing::SharedData;

// Runs `f`, expects s2d::Error whose message contains every one of `parts`.
template <class F>
void ExpectErrorContaining(F f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "no s2d::Error thrown (expected one mentioning " << parts.front() << ")";
  } catch (const Error& e) {
    for (const std::string& p : parts) {
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos)
          << "message '" << e.what() << "' lacks '" << p << "'";
    }
  }
}

struct DepthStats {
  size_t valid = 0;
  double min = 1e9, max = 0;
};

DepthStats Stats(const cv::Mat& depth) {
  DepthStats s;
  for (int r = 0; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      const float d = depth.at<float>(r, c);
      if (!(d > 0)) continue;
      ++s.valid;
      s.min = std::min<double>(s.min, d);
      s.max = std::max<double>(s.max, d);
    }
  }
  return s;
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

// ---------------------------------------------------------------- NYU raw

TEST(NyuRaw, DisparityIsLittleEndianAnd2047BecomesNoDepth) {
  const std::string pgm = SharedData("single_frames/NYU_depth.pgm");
  const cv::Mat disparity = ReadNyuRawDisparity(pgm);
  ASSERT_EQ(disparity.size(), cv::Size(640, 480));
  EXPECT_EQ(disparity.at<uint16_t>(0, 0), 2047);  // README: the first sample is 2047
  const cv::Mat depth = NyuDisparityToDepth(disparity);
  size_t none = 0, measured = 0;
  for (int r = 0; r < 480; ++r) {
    for (int c = 0; c < 640; ++c) {
      const uint16_t d = disparity.at<uint16_t>(r, c);
      const float z = depth.at<float>(r, c);
      if (d == 2047) {
        EXPECT_EQ(z, 0.f);
        ++none;
      } else {
        ASSERT_GE(z, 0.5f) << "at " << r << "," << c << " d=" << d;
        ASSERT_LE(z, 10.f);
        EXPECT_NEAR(z, std::min(10.0, 351.3 / (1092.5 - d)), 1e-5);
        ++measured;
      }
    }
  }
  EXPECT_GT(none, 1000u);
  EXPECT_GT(measured, 200000u);
  // Big-endian reading (the PGM standard) would give nonsense like 0xFF07.
  const cv::Mat standard = ReadNetpbm(pgm, /*little_endian=*/false);
  EXPECT_EQ(standard.at<uint16_t>(0, 0), 0xFF07);
}

TEST(NyuRaw, CalibrationIsAProperRigidMotion) {
  const Eigen::Isometry3d t = NyuRgbFromDepth();
  EXPECT_NEAR(t.linear().determinant(), 1.0, 1e-6);
  EXPECT_LT((t.linear() - Eigen::Matrix3d::Identity()).norm(), 0.02);
  // The colour camera sits 2.5 cm along +x of the depth camera.
  EXPECT_NEAR(t.translation().x(), -0.025, 1e-3);
  EXPECT_LT(t.translation().tail<2>().norm(), 2e-3);
}

TEST(NyuRaw, FrameProjectsDepthIntoColourCamera) {
  const RgbdFrame f = ReadNyuRawFrame(SharedData("single_frames/NYU_color.ppm"),
                                      SharedData("single_frames/NYU_depth.pgm"));
  ASSERT_EQ(f.rgb.type(), CV_8UC3);
  ASSERT_EQ(f.depth.type(), CV_32F);
  EXPECT_EQ(f.rgb.size(), cv::Size(640, 480));
  EXPECT_TRUE(f.camera.HasDistortion());
  EXPECT_NEAR(f.camera.fx(), 518.858, 1e-3);
  const DepthStats s = Stats(f.depth);
  // Projection leaves some holes (occlusion, the two cameras' different fields of view).
  EXPECT_GT(s.valid, 0.6 * 640 * 480);
  EXPECT_GE(s.min, 0.5);
  EXPECT_LE(s.max, 10.0);
  // Depth changes by at most the baseline-induced amount between cameras: the
  // median depth of the projected map matches that of the raw map within 5 cm.
  auto median = [](const cv::Mat& d) {
    std::vector<float> v;
    for (int r = 0; r < d.rows; ++r)
      for (int c = 0; c < d.cols; ++c)
        if (d.at<float>(r, c) > 0) v.push_back(d.at<float>(r, c));
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  const cv::Mat raw =
      NyuDisparityToDepth(ReadNyuRawDisparity(SharedData("single_frames/NYU_depth.pgm")));
  EXPECT_NEAR(median(f.depth), median(raw), 0.05);
}

// Mean colour-gradient magnitude at depth discontinuities: high when depth
// edges land on colour edges, i.e. when depth is registered to colour.
double EdgeAlignment(const cv::Mat& depth, const cv::Mat& rgb) {
  cv::Mat grey, gx, gy, mag;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  grey.convertTo(grey, CV_32F);
  cv::Sobel(grey, gx, CV_32F, 1, 0);
  cv::Sobel(grey, gy, CV_32F, 0, 1);
  cv::magnitude(gx, gy, mag);
  double sum = 0;
  size_t n = 0;
  for (int r = 1; r + 1 < depth.rows; ++r) {
    for (int c = 1; c + 1 < depth.cols; ++c) {
      const float a = depth.at<float>(r, c - 1), b = depth.at<float>(r, c + 1);
      if (a > 0 && b > 0 && std::abs(a - b) > 0.15) {
        sum += mag.at<float>(r, c);
        ++n;
      }
    }
  }
  return n > 500 ? sum / n : 0;
}

TEST(NyuRaw, ProjectedDepthEdgesMeetColourEdges) {
  const RgbdFrame f = ReadNyuRawFrame(SharedData("single_frames/NYU_color.ppm"),
                                      SharedData("single_frames/NYU_depth.pgm"));
  const cv::Mat raw =
      NyuDisparityToDepth(ReadNyuRawDisparity(SharedData("single_frames/NYU_depth.pgm")));
  // The same projection with the baseline's sign flipped (the toolbox's R is
  // -rotation, an easy sign to get wrong) must align clearly worse.
  Eigen::Isometry3d flipped = NyuRgbFromDepth();
  flipped.translation() *= -1;
  const cv::Mat wrong =
      ProjectDepthIntoCamera(raw, NyuDepthCamera(), PinholeCamera::NyuColor(), flipped);
  const double good = EdgeAlignment(f.depth, f.rgb), bad = EdgeAlignment(wrong, f.rgb);
  std::printf("NYU raw edge alignment: %.1f (flipped baseline %.1f)\n", good, bad);
  EXPECT_GT(good, 1.3 * bad);
}

TEST(DepthRegistration, EachPointLandsWhereTheOtherCameraSeesIt) {
  const PinholeCamera depth_cam(585, 585, 320, 240, 640, 480);
  const PinholeCamera colour_cam(526.5, 526.5, 322, 238, 640, 480);
  Eigen::Isometry3d colour_from_depth = Eigen::Isometry3d::Identity();
  colour_from_depth.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()).toRotationMatrix();
  colour_from_depth.translation() = Eigen::Vector3d(-0.03, 0.01, 0);
  cv::Mat depth(480, 640, CV_32F, cv::Scalar(0));
  depth.at<float>(50, 100) = 1.5f;  // a far point and a near one that hides it
  depth.at<float>(300, 400) = 3.0f;
  depth.at<float>(301, 400) = 2.0f;
  const cv::Mat out = ProjectDepthIntoCamera(depth, depth_cam, colour_cam, colour_from_depth);
  ASSERT_EQ(out.size(), cv::Size(640, 480));
  // Where each point should land, and the nearest depth per pixel.
  std::map<std::pair<int, int>, double> expected;
  for (const auto& [px, z] : std::vector<std::pair<Eigen::Vector2d, double>>{
           {{100, 50}, 1.5}, {{400, 300}, 3.0}, {{400, 301}, 2.0}}) {
    const Eigen::Vector3d p = colour_from_depth * depth_cam.Unproject(px, z);
    const Eigen::Vector2d q = colour_cam.Project(p);
    const std::pair<int, int> at(static_cast<int>(std::lround(q.y())),
                                 static_cast<int>(std::lround(q.x())));
    auto it = expected.find(at);
    if (it == expected.end() || p.z() < it->second) expected[at] = p.z();
  }
  int nonzero = 0;
  for (int r = 0; r < out.rows; ++r)
    for (int c = 0; c < out.cols; ++c) nonzero += out.at<float>(r, c) > 0;
  EXPECT_EQ(nonzero, static_cast<int>(expected.size()));
  for (const auto& [at, z] : expected) EXPECT_NEAR(out.at<float>(at.first, at.second), z, 1e-5);
  EXPECT_THROW(
      ProjectDepthIntoCamera(depth, colour_cam.Resized(320, 240), colour_cam, colour_from_depth),
      Error);
}

TEST(DepthRegistration, KitchenDepthRegisteredMeetsColourEdgesAndPosesMoveToTheColourCamera) {
  // kitchen_sequence's depth is the depth camera's (585 px); its colour camera,
  // fitted by scripts/rgbd_edge_alignment.py, is 526.5 px, 3 cm along x.
  SequenceOptions options;
  options.camera = PinholeCamera(526.5, 526.5, 322, 238, 0, 0);
  DepthRegistration r;
  r.depth_camera = PinholeCamera(585, 585, 320, 240, 0, 0);
  r.depth_from_colour.translation() = Eigen::Vector3d(0.03, 0, 0);
  options.depth_registration = r;
  const auto as_given = OpenSequence(SharedData("kitchen_sequence[0:500:100]"));
  const auto registered = OpenSequence(SharedData("kitchen_sequence[0:500:100]"), options);
  EXPECT_NE(registered->CameraSource().find("depth registered"), std::string::npos);
  double before = 0, after = 0;
  for (size_t i = 0; i < as_given->size(); ++i) {
    const RgbdFrame a = as_given->Frame(i), b = registered->Frame(i);
    EXPECT_DOUBLE_EQ(b.camera.fx(), 526.5);
    before += EdgeAlignment(a.depth, a.rgb);
    after += EdgeAlignment(b.depth, b.rgb);
    ASSERT_TRUE(a.world_from_cam && b.world_from_cam);
    const Eigen::Vector3d moved = b.world_from_cam->translation() - a.world_from_cam->translation();
    EXPECT_NEAR((moved - a.world_from_cam->linear() * Eigen::Vector3d(0.03, 0, 0)).norm(), 0, 1e-9);
  }
  std::printf("kitchen edge alignment: as given %.1f, registered %.1f\n", before, after);
  EXPECT_GT(after, 1.2 * before);
}

// Runs scripts/rgbd_pose_consistency.py on `sequence` (kitchen_sequence
// unless named) with `options`; its stdout and stderr go to *out. False when
// it cannot start or fails.
bool RunPoseConsistencyScript(const std::string& options, std::string* out,
                              const std::string& sequence = "kitchen_sequence") {
  return testing::RunShell("/usr/bin/python3 " + testing::SourceDir() +
                               "/scripts/rgbd_pose_consistency.py " + SharedData(sequence) + " " +
                               options,
                           out) == 0;
}

// The median angle ratio of --pnp's two-frame PnP rotations to the ground
// truth's (0 when the script fails or prints none).
double PnpRotationRatio(const std::string& sequence, const std::string& options) {
  std::string out;
  double ratio = 0;
  const bool ran = RunPoseConsistencyScript(options, &out, sequence);
  const size_t at = out.find("median angle ratio");
  if (!ran || at == std::string::npos ||
      std::sscanf(out.c_str() + at, "median angle ratio %lf", &ratio) != 1)
    ADD_FAILURE() << sequence << " " << options << ":\n" << out;
  std::printf("%s %s: median angle ratio %.3f\n", sequence.c_str(), options.c_str(), ratio);
  return ratio;
}

// --pnp on box_sequence, whose depth is registered and calibration known: at
// its focal length the images turn as its ground truth does; 9 % too long a
// focal length shows as rotations that large (the ratio follows the focal
// length). On kitchen_sequence at the colour camera fitted under the ground
// truth the images turn 7 % less than its poses: the VO's rotation gain there
// (0.93) is no worse than PnP on the true depth (docs/results/vo.md).
TEST(DepthRegistration, PoseConsistencyScriptPnpRotationGain) {
  const double box =
      PnpRotationRatio("box_sequence", "--gap 5 --every 2 --pnp 615.195,615.195,298.443,247.519");
  EXPECT_NEAR(box, 1.0, 0.03);
  EXPECT_GT(PnpRotationRatio("box_sequence", "--gap 5 --every 2 --pnp 560,560,298.443,247.519"),
            box + 0.03);
  const double kitchen =
      PnpRotationRatio("kitchen_sequence", "--gap 10 --every 10 --pnp 524.1,530.3,312.8,240.8");
  EXPECT_GT(kitchen, 0.85);
  EXPECT_LT(kitchen, 0.97);
}

// scripts/rgbd_pose_consistency.py on kitchen_sequence: its KinectFusion
// poses agree with its depth images at the depth camera's 585 px, and with
// its colour images only at a shorter focal length (docs/results/vo.md).
TEST(DepthRegistration, PoseConsistencyScriptFindsTheDepthCamerasFocalLength) {
  std::string out;
  ASSERT_TRUE(RunPoseConsistencyScript("--every 100", &out)) << out;
  const size_t depth = out.find("best per pair:");
  const size_t colour = out.find("best per pair:", depth + 1);
  ASSERT_NE(colour, std::string::npos) << out;
  double depth_median = 0, colour_median = 0;
  ASSERT_EQ(std::sscanf(out.c_str() + out.find("median", depth), "median %lf", &depth_median), 1);
  ASSERT_EQ(std::sscanf(out.c_str() + out.find("median", colour), "median %lf", &colour_median), 1);
  EXPECT_EQ(depth_median, 585) << out;
  EXPECT_GE(colour_median, 475) << out;
  EXPECT_LE(colour_median, 550) << out;
}

// --fit: the colour camera's focal lengths under the ground-truth poses land
// near a Kinect v1 colour camera's (about 525 px), far from the depth
// camera's 585 px that the sequence ships; the two halves of the pairs agree.
TEST(DepthRegistration, PoseConsistencyScriptFitsTheColourCamera) {
  std::string out;
  ASSERT_TRUE(RunPoseConsistencyScript("--gap 10 --every 10 --fit", &out)) << out;
  const auto focal_lengths = [&out](const std::string& row) {
    const size_t at = out.find(row);
    std::pair<double, double> f{0, 0};
    if (at == std::string::npos ||
        std::sscanf(out.c_str() + at + row.size(), "%lf %lf", &f.first, &f.second) != 2)
      ADD_FAILURE() << "no row '" << row << "' in:\n" << out;
    return f;
  };
  const auto [fx, fy] = focal_lengths("all pairs");
  const auto [even_fx, even_fy] = focal_lengths("even pairs");
  const auto [odd_fx, odd_fy] = focal_lengths("odd pairs");
  EXPECT_GT(fx, 495) << out;
  EXPECT_LT(fx, 545) << out;
  EXPECT_GT(fy, 505) << out;
  EXPECT_LT(fy, 555) << out;
  EXPECT_LT(std::abs(even_fx - odd_fx), 40) << out;
  EXPECT_LT(std::abs(even_fy - odd_fy), 40) << out;
}

// A raw scene folder built from the single frame under raw names.
std::string MakeNyuRawScene(const std::string& index_extra = "") {
  const std::string dir = JoinPath(MakeTempDir(), "bedroom_0001");
  MakeDirectories(dir);
  const std::string r = "r-1294886362.677570-3144091341.ppm";
  const std::string d = "d-1294886362.665769-3143255701.pgm";
  fs::copy_file(SharedData("single_frames/NYU_color.ppm"), JoinPath(dir, r));
  fs::copy_file(SharedData("single_frames/NYU_depth.pgm"), JoinPath(dir, d));
  WriteText(JoinPath(dir, "INDEX.txt"),
            "a-1294886362.670000-3143500000.dump\n" + d + "\n" + r + "\n" + index_extra);
  return dir;
}

TEST(NyuRaw, SceneFolderSyncsByTimestamp) {
  const std::string dir = MakeNyuRawScene();
  EXPECT_EQ(DetectSequenceFormat(dir), "nyu_raw");
  const auto seq = OpenSequence(dir);
  ASSERT_EQ(seq->size(), 1u);
  EXPECT_FALSE(seq->HasGroundTruthPoses());
  const RgbdFrame f = seq->Frame(0);
  EXPECT_NEAR(f.timestamp, 1294886362.677570, 1e-6);
  const RgbdFrame direct = ReadNyuRawFrame(SharedData("single_frames/NYU_color.ppm"),
                                           SharedData("single_frames/NYU_depth.pgm"));
  EXPECT_EQ(cv::norm(f.depth, direct.depth, cv::NORM_INF), 0.0);
  fs::remove_all(fs::path(dir).parent_path());
}

TEST(NyuRaw, BadIndexLineNamesFileAndLine) {
  const std::string dir = MakeNyuRawScene("r-notatime-12.ppm\n");
  ExpectErrorContaining([&] { OpenSequence(dir); }, {JoinPath(dir, "INDEX.txt") + ":4"});
  fs::remove_all(fs::path(dir).parent_path());
}

TEST(NyuRaw, TruncatedPgmNamesFile) {
  const std::string dir = MakeTempDir();
  const std::string bad = JoinPath(dir, "d-1.0-1.pgm");
  const std::string data = ReadTextFile(SharedData("single_frames/NYU_depth.pgm"));
  WriteText(bad, data.substr(0, data.size() / 2));
  ExpectErrorContaining([&] { ReadNyuRawDisparity(bad); }, {bad, "truncated"});
  fs::remove_all(dir);
}

// ------------------------------------------------------------ frame layout

TEST(FrameLayout, BoxSequenceOpens) {
  const std::string dir = SharedData("box_sequence");
  EXPECT_EQ(DetectSequenceFormat(dir), "frame");
  const auto seq = OpenSequence(dir);
  EXPECT_EQ(seq->Format(), "frame");
  EXPECT_EQ(seq->size(), 50u);
  EXPECT_TRUE(seq->HasGroundTruthPoses());
  EXPECT_TRUE(seq->HasDepth());
  EXPECT_NEAR(seq->Camera().fx(), 615.195, 1e-3);
  EXPECT_NEAR(seq->Camera().cy(), 247.519, 1e-3);
  EXPECT_EQ(seq->CameraSource(), "intrinsics.K.txt");
  const RgbdFrame f0 = seq->Frame(0);
  EXPECT_EQ(f0.name, "frame-000015");
  ASSERT_TRUE(f0.world_from_cam.has_value());
  EXPECT_LT((f0.world_from_cam->matrix() - Eigen::Matrix4d::Identity()).norm(), 1e-12);
  const DepthStats s = Stats(f0.depth);
  EXPECT_GT(s.valid, 0.2 * 640 * 480);
  EXPECT_LT(s.valid, 0.5 * 640 * 480);  // ~66 % empty (projected grid)
  EXPECT_GT(s.min, 0.1);
  EXPECT_LT(s.max, 3.0);
  EXPECT_EQ(seq->Frame(49).name, "frame-000113");
}

// Fraction of pixels of frame i (with depth) whose back-projection, moved by
// the poses and projected into frame j, meets frame j's depth within tol.
double Agreement(const RgbdFrame& fi, const RgbdFrame& fj, const Eigen::Isometry3d& j_from_i,
                 double tol) {
  size_t overlap = 0, agree = 0;
  for (int r = 0; r < fi.depth.rows; r += 2) {
    for (int c = 0; c < fi.depth.cols; c += 2) {
      const float z = fi.depth.at<float>(r, c);
      if (!(z > 0)) continue;
      const Eigen::Vector3d p = j_from_i * fi.camera.Unproject(Eigen::Vector2d(c, r), z);
      Eigen::Vector2d px;
      if (!fj.camera.Project(p, &px)) continue;
      const int u = static_cast<int>(std::lround(px.x())),
                v = static_cast<int>(std::lround(px.y()));
      if (u < 0 || v < 0 || u >= fj.depth.cols || v >= fj.depth.rows) continue;
      const float zj = fj.depth.at<float>(v, u);
      if (!(zj > 0)) continue;
      ++overlap;
      agree += std::abs(zj - p.z()) < tol;
    }
  }
  return overlap > 1000 ? static_cast<double>(agree) / overlap : 0.0;
}

TEST(FrameLayout, BoxSequenceFramesConsistentUnderPoses) {
  const auto seq = OpenSequence(SharedData("box_sequence"));
  for (size_t i : {0, 20, 40}) {
    const size_t j = i + 5;
    const RgbdFrame fi = seq->Frame(i), fj = seq->Frame(j);
    const Eigen::Isometry3d j_from_i = fj.world_from_cam->inverse() * *fi.world_from_cam;
    const double with_poses = Agreement(fi, fj, j_from_i, 0.02);
    const double without = Agreement(fi, fj, Eigen::Isometry3d::Identity(), 0.02);
    std::printf("box_sequence %zu -> %zu: %.3f agree within 2 cm (%.3f ignoring poses)\n", i, j,
                with_poses, without);
    EXPECT_GT(with_poses, 0.8) << "frames " << i << ", " << j;
    // The poses carry information: ignoring them agrees clearly less.
    EXPECT_LT(without, with_poses - 0.1) << "frames " << i << ", " << j;
  }
}

TEST(FrameLayout, MissingPoseAndTruncatedImageAreErrors) {
  const std::string dir = MakeTempDir();
  const std::string src = SharedData("box_sequence");
  for (const char* n : {"frame-000015", "frame-000017"}) {
    for (const char* ext : {".color.png", ".depth.png", ".pose.txt"}) {
      fs::copy_file(JoinPath(src, std::string(n) + ext), JoinPath(dir, std::string(n) + ext));
    }
  }
  // No intrinsics: asks for them.
  ExpectErrorContaining([&] { OpenSequence(dir); }, {dir, "intrinsics"});
  fs::copy_file(JoinPath(src, "intrinsics.K.txt"), JoinPath(dir, "intrinsics.K.txt"));
  EXPECT_EQ(OpenSequence(dir)->size(), 2u);
  // Depth is millimetres; 0 and 65535 mean no measurement.
  {
    cv::Mat raw(480, 640, CV_16U, cv::Scalar(1234));
    raw.at<uint16_t>(1, 2) = 65535;
    raw.at<uint16_t>(3, 4) = 0;
    cv::imwrite(JoinPath(dir, "frame-000015.depth.png"), raw);
    const RgbdFrame f = OpenSequence(dir)->Frame(0);
    EXPECT_FLOAT_EQ(f.depth.at<float>(0, 0), 1.234f);
    EXPECT_EQ(f.depth.at<float>(1, 2), 0.f);
    EXPECT_EQ(f.depth.at<float>(3, 4), 0.f);
  }
  // A pose file that does not parse.
  WriteText(JoinPath(dir, "frame-000017.pose.txt"), "1 0 0\n0 1 zero\n");
  ExpectErrorContaining([&] { OpenSequence(dir); }, {JoinPath(dir, "frame-000017.pose.txt")});
  // One pose missing.
  fs::remove(JoinPath(dir, "frame-000017.pose.txt"));
  ExpectErrorContaining([&] { OpenSequence(dir); },
                        {JoinPath(dir, "frame-000017.pose.txt"), "missing"});
  fs::copy_file(JoinPath(src, "frame-000017.pose.txt"), JoinPath(dir, "frame-000017.pose.txt"));
  // A truncated colour image fails when the frame is loaded, naming the file.
  const std::string png = JoinPath(dir, "frame-000017.color.png");
  const std::string data = ReadTextFile(png);
  WriteText(png, data.substr(0, 1000));
  const auto seq = OpenSequence(dir);
  ExpectErrorContaining([&] { seq->Frame(1); }, {png});
  fs::remove_all(dir);
}

// --------------------------------------------------- NYU HDF5 and color/depth

TEST(NyuH5, ParentFolderDescendsAndMatchesNyuFive) {
  const std::string parent = SharedData("nyu_h5");
  EXPECT_EQ(DetectSequenceFormat(parent), "nyu_h5");
  const auto h5 = OpenSequence(parent);
  EXPECT_EQ(h5->Name(), "official");
  const auto five = OpenSequence(SharedData("nyu_five"));
  EXPECT_EQ(five->Format(), "color_depth");
  ASSERT_EQ(h5->size(), 5u);
  ASSERT_EQ(five->size(), 5u);
  EXPECT_TRUE(five->HasGroundTruthPoses());
  EXPECT_FALSE(h5->HasGroundTruthPoses());
  EXPECT_NE(five->CameraSource().find("guess"), std::string::npos);
  for (size_t i = 0; i < 5; ++i) {
    const RgbdFrame a = h5->Frame(i), b = five->Frame(i);
    ASSERT_EQ(a.depth.size(), b.depth.size());
    EXPECT_LT(cv::norm(a.depth, b.depth, cv::NORM_INF), 1e-3) << "frame " << i;
    EXPECT_LT(cv::norm(a.rgb, b.rgb, cv::NORM_L1) / a.rgb.total(), 1.0) << "frame " << i;
    const DepthStats s = Stats(a.depth);
    EXPECT_GT(s.valid, 0.5 * a.depth.total());
    EXPECT_GT(s.min, 0.3);
    EXPECT_LT(s.max, 10.0);
    EXPECT_FALSE(a.camera.HasDistortion());
    EXPECT_NEAR(a.camera.fx(), PinholeCamera::NyuColor().fx(), 1e-9);
  }
}

TEST(NyuH5, BadFilesNameThePath) {
  const std::string dir = MakeTempDir();
  const std::string bad = JoinPath(dir, "00001.h5");
  WriteText(bad, "not hdf5 at all");
  ExpectErrorContaining([&] { OpenSequence(dir); }, {bad});
  fs::remove_all(dir);
}

// Writes an .h5 file with the given uint8 / float32 datasets.
void WriteH5(const std::string& path,
             const std::vector<std::pair<std::string, std::vector<hsize_t>>>& u8,
             const std::vector<std::pair<std::string, std::vector<hsize_t>>>& f32) {
  H5::H5File file(path, H5F_ACC_TRUNC);
  for (const auto& [name, dims] : u8) {
    H5::DataSpace space(static_cast<int>(dims.size()), dims.data());
    size_t n = 1;
    for (hsize_t d : dims) n *= d;
    std::vector<uint8_t> data(n, 7);
    file.createDataSet(name, H5::PredType::NATIVE_UINT8, space)
        .write(data.data(), H5::PredType::NATIVE_UINT8);
  }
  for (const auto& [name, dims] : f32) {
    H5::DataSpace space(static_cast<int>(dims.size()), dims.data());
    size_t n = 1;
    for (hsize_t d : dims) n *= d;
    std::vector<float> data(n, 2.5f);
    file.createDataSet(name, H5::PredType::NATIVE_FLOAT, space)
        .write(data.data(), H5::PredType::NATIVE_FLOAT);
  }
}

TEST(NyuH5, MissingDatasetAndWrongShapeAreErrors) {
  const std::string dir = MakeTempDir();
  const std::string path = JoinPath(dir, "00001.h5");
  WriteH5(path, {}, {{"depth", {48, 64}}});
  ExpectErrorContaining([&] { OpenSequence(dir); }, {path, "'rgb'"});
  WriteH5(path, {{"rgb", {48, 64, 3}}}, {{"depth", {48, 64}}});  // channel-last: wrong
  ExpectErrorContaining([&] { OpenSequence(dir); }, {path, "shape (48, 64, 3)"});
  WriteH5(path, {{"rgb", {3, 48, 64}}}, {{"depth", {48, 60}}});
  ExpectErrorContaining([&] { OpenSequence(dir); }, {path, "'depth' has shape (48, 60)"});
  // A well-formed small file reads, with the NYU camera rescaled to its size.
  WriteH5(path, {{"rgb", {3, 48, 64}}}, {{"depth", {48, 64}}});
  const auto seq = OpenSequence(dir);
  const RgbdFrame f = seq->Frame(0);
  EXPECT_EQ(f.rgb.size(), cv::Size(64, 48));
  EXPECT_EQ(f.rgb.at<cv::Vec3b>(3, 3), cv::Vec3b(7, 7, 7));
  EXPECT_FLOAT_EQ(f.depth.at<float>(10, 10), 2.5f);
  EXPECT_NEAR(f.camera.fx(), PinholeCamera::NyuColor().fx() / 10, 1e-9);
  fs::remove_all(dir);
}

TEST(ColorDepth, IclNuimUsesNegativeFyAndFiveThousandUnits) {
  const auto seq = OpenSequence(SharedData("iclnuim_five"));
  EXPECT_EQ(seq->Format(), "color_depth");
  EXPECT_EQ(seq->size(), 5u);
  EXPECT_DOUBLE_EQ(seq->Camera().fy(), -480.0);
  EXPECT_NE(seq->CameraSource().find("ICL"), std::string::npos);
  const RgbdFrame f = seq->Frame(0);
  const DepthStats s = Stats(f.depth);
  EXPECT_EQ(s.valid, f.depth.total());  // synthetic: no holes
  EXPECT_GT(s.min, 0.3);
  EXPECT_LT(s.max, 10.0);
  // A pixel below the centre unprojects to y < 0 with ICL's negative fy.
  EXPECT_LT(f.camera.Unproject({319.5, 400}, 2.0).y(), 0);
  EXPECT_NEAR(f.camera.Project(f.camera.Unproject({100, 400}, 2.0)).y(), 400, 1e-9);
}

TEST(ColorDepth, IclNuimFramesConsistentUnderPosesWithNegativeFy) {
  // Checks the negative-fy camera and pose.txt's convention together: frames
  // far apart, so only part of each view overlaps.
  const auto seq = OpenSequence(SharedData("iclnuim_five"));
  for (const auto& [i, j] : std::vector<std::pair<size_t, size_t>>{{0, 1}, {3, 4}}) {
    const RgbdFrame fi = seq->Frame(i), fj = seq->Frame(j);
    const Eigen::Isometry3d j_from_i = fj.world_from_cam->inverse() * *fi.world_from_cam;
    const double with_poses = Agreement(fi, fj, j_from_i, 0.05);
    const double without = Agreement(fi, fj, Eigen::Isometry3d::Identity(), 0.05);
    std::printf("iclnuim_five %zu -> %zu: %.3f agree within 5 cm (%.3f ignoring poses)\n", i, j,
                with_poses, without);
    EXPECT_GT(with_poses, 0.55);
    EXPECT_LT(without, with_poses - 0.3);
  }
  // Control: the same poses with a positive fy do not fit.
  SequenceOptions positive_fy;
  positive_fy.camera = PinholeCamera(481.2, 480.0, 319.5, 239.5, 640, 480);
  const auto wrong = OpenSequence(SharedData("iclnuim_five"), positive_fy);
  const RgbdFrame f3 = wrong->Frame(3), f4 = wrong->Frame(4);
  EXPECT_LT(Agreement(f3, f4, f4.world_from_cam->inverse() * *f3.world_from_cam, 0.05), 0.3);
}

TEST(ColorDepth, BadPoseLineAndUnknownCameraAreErrors) {
  const std::string dir = JoinPath(MakeTempDir(), "my_scans");
  MakeDirectories(JoinPath(dir, "color"));
  MakeDirectories(JoinPath(dir, "depth"));
  const std::string src = SharedData("iclnuim_five");
  for (const char* n : {"1", "2"}) {
    fs::copy_file(JoinPath(src, std::string("color/") + n + ".png"),
                  JoinPath(dir, std::string("color/") + n + ".png"));
    fs::copy_file(JoinPath(src, std::string("depth/") + n + ".png"),
                  JoinPath(dir, std::string("depth/") + n + ".png"));
  }
  ExpectErrorContaining([&] { OpenSequence(dir); }, {dir, "intrinsics"});
  WriteText(JoinPath(dir, "intrinsics.txt"), "# fx fy cx cy w h\n481.2 -480 319.5 239.5 640 480\n");
  EXPECT_EQ(OpenSequence(dir)->CameraSource(), "intrinsics.txt");
  WriteText(JoinPath(dir, "pose.txt"), "# poses\n0 0 0 0 0 0 1\n0 0 x 0 0 0 1\n");
  ExpectErrorContaining([&] { OpenSequence(dir); }, {JoinPath(dir, "pose.txt") + ":3"});
  WriteText(JoinPath(dir, "pose.txt"), "0 0 0 0 0 0 1\n");
  ExpectErrorContaining([&] { OpenSequence(dir); }, {JoinPath(dir, "pose.txt"), "1 poses"});
  fs::remove(JoinPath(dir, "depth/2.png"));
  ExpectErrorContaining([&] { OpenSequence(dir); }, {JoinPath(dir, "depth"), "missing"});
  WriteText(JoinPath(dir, "intrinsics.txt"), "481.2 -480 319.5\n");
  ExpectErrorContaining([&] { ReadIntrinsicsFile(JoinPath(dir, "intrinsics.txt")); },
                        {JoinPath(dir, "intrinsics.txt") + ":1"});
  fs::remove_all(fs::path(dir).parent_path());
}

// ----------------------------------------------------------- single frames

TEST(ImagePairs, SingleFramesDecodePerDataset) {
  const auto seq = OpenSequence(SharedData("single_frames"));
  EXPECT_EQ(seq->Format(), "images");
  ASSERT_EQ(seq->size(), 3u);
  EXPECT_NE(seq->CameraSource().find("GUESS"), std::string::npos);
  bool saw_tum = false, saw_sun = false, saw_nyu = false;
  for (size_t i = 0; i < seq->size(); ++i) {
    const RgbdFrame f = seq->Frame(i);
    const DepthStats s = Stats(f.depth);
    EXPECT_EQ(f.depth.size(), f.rgb.size());
    if (f.name == "TUM") {
      saw_tum = true;
      EXPECT_NEAR(f.camera.fx(), 517.3, 1e-9);
      EXPECT_GT(s.valid, 0.5 * f.depth.total());
      EXPECT_GT(s.min, 0.3);  // Kinect minimum range
      EXPECT_LT(s.max, 10.0);
      // /5000 checked against the raw PNG value at a valid pixel.
      const cv::Mat raw =
          cv::imread(SharedData("single_frames/TUM_depth.png"), cv::IMREAD_ANYDEPTH);
      for (int r = 200; r < 480; ++r) {
        if (raw.at<uint16_t>(r, 320) == 0) continue;
        EXPECT_FLOAT_EQ(f.depth.at<float>(r, 320), raw.at<uint16_t>(r, 320) / 5000.0f);
        break;
      }
    } else if (f.name == "SUN") {
      saw_sun = true;
      EXPECT_GT(s.valid, 0.3 * f.depth.total());
      EXPECT_GT(s.min, 0.2);
      EXPECT_LT(s.max, 12.0);
    } else if (f.name == "NYU") {
      saw_nyu = true;
      EXPECT_TRUE(f.camera.HasDistortion());
      EXPECT_GE(s.min, 0.5);
    }
  }
  EXPECT_TRUE(saw_tum && saw_sun && saw_nyu);
}

// -------------------------------------------------------------------- KITTI

TEST(Kitti, SparseLidarDepthInCamera2) {
  const auto seq = OpenSequence(SharedData("kitti_three"));
  EXPECT_EQ(seq->Format(), "kitti");
  ASSERT_EQ(seq->size(), 3u);
  EXPECT_FALSE(seq->HasDepth());
  for (size_t i = 0; i < 3; ++i) {
    const RgbdFrame f = seq->Frame(i);
    EXPECT_TRUE(f.depth.empty());
    ASSERT_EQ(f.sparse_depth.size(), f.rgb.size());
    EXPECT_EQ(f.camera.width(), f.rgb.cols);  // sizes vary per frame
    EXPECT_NEAR(f.camera.fx(), 721.5, 15.0);
    const DepthStats s = Stats(f.sparse_depth);
    EXPECT_GT(s.valid, 10000u) << f.name;
    EXPECT_LT(s.valid, 0.2 * f.sparse_depth.total()) << f.name;  // sparse
    EXPECT_GT(s.min, 1.0);
    EXPECT_LT(s.max, 80.0 + 1e-3);
  }
  EXPECT_NE(seq->Frame(0).rgb.size(), seq->Frame(1).rgb.size());
}

TEST(Kitti, MissingScanAndBadScanSizeAreErrors) {
  const std::string dir = MakeTempDir();
  const std::string src = SharedData("kitti_three");
  for (const char* sub : {"image_2", "velodyne", "calib"}) MakeDirectories(JoinPath(dir, sub));
  fs::copy_file(JoinPath(src, "image_2/000001.png"), JoinPath(dir, "image_2/000001.png"));
  fs::copy_file(JoinPath(src, "calib/000001.txt"), JoinPath(dir, "calib/000001.txt"));
  ExpectErrorContaining([&] { OpenSequence(dir); }, {JoinPath(dir, "velodyne/000001.bin")});
  WriteText(JoinPath(dir, "velodyne/000001.bin"), "abcdefg");
  const auto seq = OpenSequence(dir);
  ExpectErrorContaining([&] { seq->Frame(0); }, {JoinPath(dir, "velodyne/000001.bin"), "16"});
  WriteText(JoinPath(dir, "calib/000001.txt"), "P2: 1 2 3\n");
  ExpectErrorContaining([&] { ReadKittiCalibration(JoinPath(dir, "calib/000001.txt")); },
                        {JoinPath(dir, "calib/000001.txt") + ":1", "P2"});
  fs::remove_all(dir);
}

// ---------------------------------------------------------------------- TUM

// Writes a small TUM-layout folder: 3 frames, depth time stamps jittered by
// < 0.02 s, one extra depth image far from any colour image.
std::string MakeTumFolder(const std::string& name, bool with_intrinsics) {
  const std::string dir = JoinPath(MakeTempDir(), name);
  MakeDirectories(JoinPath(dir, "rgb"));
  MakeDirectories(JoinPath(dir, "depth"));
  std::string rgb_txt = "# color images\n", depth_txt = "# depth maps\n";
  std::string gt_txt = "# timestamp tx ty tz qx qy qz qw\n";
  for (int i = 0; i < 3; ++i) {
    cv::Mat rgb(480, 640, CV_8UC3, cv::Scalar(10 * i, 20, 30));
    cv::Mat depth(480, 640, CV_32F, cv::Scalar(1.0 + i));
    depth.at<float>(0, 0) = 0;
    const double t = 10 + i * 0.1;
    const std::string stem = std::to_string(i);
    WriteRgb(JoinPath(dir, "rgb/" + stem + ".png"), rgb);
    WriteDepth16(JoinPath(dir, "depth/" + stem + ".png"), depth, 5000);
    rgb_txt += std::to_string(t) + " rgb/" + stem + ".png\n";
    depth_txt += std::to_string(t + 0.011 * (i - 1)) + " depth/" + stem + ".png\n";
    gt_txt += std::to_string(t + 0.005) + " " + std::to_string(i) + " 0 0 0 0 0 1\n";
  }
  depth_txt += "50.0 depth/0.png\n";
  WriteText(JoinPath(dir, "rgb.txt"), rgb_txt);
  WriteText(JoinPath(dir, "depth.txt"), depth_txt);
  WriteText(JoinPath(dir, "groundtruth.txt"), gt_txt);
  if (with_intrinsics) {
    WriteIntrinsicsFile(JoinPath(dir, "intrinsics.txt"),
                        PinholeCamera(600, 601, 320, 240, 640, 480, {0.1, 0, 0, 0, 0}));
  }
  return dir;
}

TEST(Tum, AssociatesDepthAndGroundTruthByTimestamp) {
  const std::string dir = MakeTumFolder("synthetic_room", true);
  EXPECT_EQ(DetectSequenceFormat(dir), "tum");
  const auto seq = OpenSequence(dir);
  ASSERT_EQ(seq->size(), 3u);
  EXPECT_TRUE(seq->HasGroundTruthPoses());
  EXPECT_EQ(seq->CameraSource(), "intrinsics.txt");
  EXPECT_DOUBLE_EQ(seq->Camera().fy(), 601);
  EXPECT_DOUBLE_EQ(seq->Camera().distortion().k1, 0.1);
  for (size_t i = 0; i < 3; ++i) {
    const RgbdFrame f = seq->Frame(i);
    EXPECT_NEAR(f.timestamp, 10 + 0.1 * i, 1e-6);
    EXPECT_FLOAT_EQ(f.depth.at<float>(100, 100), 1.0f + i);  // right depth file paired
    EXPECT_EQ(f.depth.at<float>(0, 0), 0.f);
    ASSERT_TRUE(f.world_from_cam.has_value());
    EXPECT_NEAR(f.world_from_cam->translation().x(), i, 1e-12);
    EXPECT_EQ(f.rgb.at<cv::Vec3b>(5, 5)[0], 10 * i);  // RGB order
  }
  fs::remove_all(fs::path(dir).parent_path());
}

TEST(Tum, IntrinsicsFromFolderNameAndOverride) {
  const std::string fr2 = MakeTumFolder("rgbd_dataset_freiburg2_xyz", false);
  auto seq = OpenSequence(fr2);
  EXPECT_DOUBLE_EQ(seq->Camera().fx(), 520.9);
  EXPECT_NE(seq->CameraSource().find("fr2"), std::string::npos);
  const std::string icl = MakeTumFolder("living_room_traj0_frei_png", false);
  EXPECT_DOUBLE_EQ(OpenSequence(icl)->Camera().fy(), -480.0);
  const std::string other = MakeTumFolder("my_capture", false);
  EXPECT_DOUBLE_EQ(OpenSequence(other)->Camera().fx(), 525.0);
  EXPECT_NE(OpenSequence(other)->CameraSource().find("default"), std::string::npos);
  SequenceOptions options;
  options.camera = PinholeCamera(400, 410, 300, 200, 0, 0);
  seq = OpenSequence(other, options);
  EXPECT_DOUBLE_EQ(seq->Frame(0).camera.fy(), 410);
  EXPECT_EQ(seq->Frame(0).camera.width(), 640);
  EXPECT_EQ(seq->CameraSource(), "given by the caller");
  for (const auto& d : {fr2, icl, other}) fs::remove_all(fs::path(d).parent_path());
}

TEST(Tum, BadIndexLineAndMissingImageAreErrors) {
  const std::string dir = MakeTumFolder("broken", true);
  WriteText(JoinPath(dir, "rgb.txt"), "10.0 rgb/0.png\nten rgb/1.png\n");
  ExpectErrorContaining([&] { OpenSequence(dir); }, {JoinPath(dir, "rgb.txt") + ":2"});
  WriteText(JoinPath(dir, "rgb.txt"), "10.0 rgb/0.png\n10.1 rgb/missing.png\n");
  const auto seq = OpenSequence(dir);
  ExpectErrorContaining([&] { seq->Frame(1); }, {JoinPath(dir, "rgb/missing.png")});
  ExpectErrorContaining([&] { seq->Frame(7); }, {"out of range"});
  // A depth image of the wrong size.
  WriteDepth16(JoinPath(dir, "depth/0.png"), cv::Mat(240, 320, CV_32F, cv::Scalar(1)), 5000);
  ExpectErrorContaining([&] { seq->Frame(0); },
                        {JoinPath(dir, "depth/0.png"), "320x240, expected 640x480"});
  WriteText(JoinPath(dir, "groundtruth.txt"), "10.0 1 2 3\n");
  ExpectErrorContaining([&] { OpenSequence(dir); }, {JoinPath(dir, "groundtruth.txt") + ":1"});
  fs::remove_all(fs::path(dir).parent_path());
}

// ------------------------------------------------------------------ detection

TEST(Detection, MissingEmptyAndUnknownFoldersAreErrors) {
  const std::string dir = MakeTempDir();
  ExpectErrorContaining([&] { OpenSequence(JoinPath(dir, "nope")); },
                        {JoinPath(dir, "nope"), "does not exist"});
  ExpectErrorContaining([&] { OpenSequence(dir); }, {dir, "empty folder"});
  WriteText(JoinPath(dir, "notes.txt"), "hello\n");
  ExpectErrorContaining([&] { OpenSequence(dir); }, {dir, "unknown dataset layout"});
  MakeDirectories(JoinPath(dir, "a"));
  MakeDirectories(JoinPath(dir, "b"));
  fs::remove(JoinPath(dir, "notes.txt"));
  ExpectErrorContaining([&] { OpenSequence(dir); }, {dir, "a, b"});
  SequenceOptions forced;
  forced.format = "bogus";
  ExpectErrorContaining([&] { OpenSequence(dir, forced); }, {"bogus"});
  fs::remove_all(dir);
}

// ---------------------------------------------------------------- frame ranges

TEST(FrameRange, SelectsFramesOfTheFolderWithoutCopies) {
  const auto all = OpenSequence(SharedData("box_sequence"));
  ASSERT_GE(all->size(), 40u);
  const auto part = OpenSequence(SharedData("box_sequence") + "[10:40:3]");
  ASSERT_EQ(part->size(), 10u);  // 10, 13, ..., 37
  EXPECT_EQ(part->Name(), all->Name() + "[10:40:3]");
  EXPECT_EQ(part->Format(), all->Format());
  EXPECT_EQ(DetectSequenceFormat(SharedData("box_sequence") + "[10:40:3]"), "frame");
  for (size_t i : {0u, 9u}) {
    const RgbdFrame a = part->Frame(i), b = all->Frame(10 + 3 * i);
    EXPECT_EQ(a.timestamp, b.timestamp);
    EXPECT_EQ(cv::norm(a.rgb, b.rgb, cv::NORM_INF), 0);
    EXPECT_EQ(cv::norm(a.depth, b.depth, cv::NORM_INF), 0);
  }
  // Open ends: [first:] to the last frame, [:end] from frame 0.
  EXPECT_EQ(OpenSequence(SharedData("box_sequence") + "[45:]")->size(), all->size() - 45);
  EXPECT_EQ(OpenSequence(SharedData("box_sequence") + "[:5]")->size(), 5u);
  EXPECT_THROW(part->Frame(10), Error);
}

TEST(FrameRange, MalformedRangesNameThePath) {
  const std::string box = SharedData("box_sequence");
  ExpectErrorContaining([&] { OpenSequence(box + "[5:2]"); }, {box + "[5:2]", "end must be after"});
  ExpectErrorContaining([&] { OpenSequence(box + "[0:9:0]"); }, {"step must be >= 1"});
  ExpectErrorContaining([&] { OpenSequence(box + "[a:9]"); }, {"'a' is not a frame number"});
  ExpectErrorContaining([&] { OpenSequence(box + "[-1:9]"); }, {"'-1' is not a frame number"});
  ExpectErrorContaining([&] { OpenSequence(box + "[3]"); }, {"[first:end]"});
  ExpectErrorContaining([&] { OpenSequence(box + "[1000:]"); },
                        {"starts at frame 1000", "frames"});
}

TEST(Detection, EveryFolderInSharedDataOpens) {
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"box_sequence", "frame"},       {"nyu_five", "color_depth"}, {"nyu_h5", "nyu_h5"},
      {"iclnuim_five", "color_depth"}, {"single_frames", "images"}, {"kitti_three", "kitti"}};
  for (const auto& [folder, format] : expected) {
    EXPECT_EQ(DetectSequenceFormat(SharedData(folder)), format) << folder;
    EXPECT_GT(OpenSequence(SharedData(folder))->size(), 0u) << folder;
  }
}

}  // namespace
}  // namespace s2d
