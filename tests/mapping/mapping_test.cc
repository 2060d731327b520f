#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <tuple>

#include <gtest/gtest.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/image_io.h"
#include "s2d/mapping/dense_map.h"
#include "test_scene.h"
#include "testing/testing.h"

namespace s2d {
namespace {

using testing::BoxRoom;
using testing::PoseAt;

PinholeCamera SmallCamera() { return PinholeCamera(130, 130, 79.5, 59.5, 160, 120); }

// Mean and 95th percentile of the distances of the points to the true surface.
std::pair<double, double> SurfaceErrorStats(const BoxRoom& room, const PointCloud& cloud) {
  std::vector<double> d;
  for (const auto& p : cloud.points) d.push_back(room.DistanceToSurface(p.cast<double>()));
  double sum = 0;
  for (double x : d) sum += x;
  std::sort(d.begin(), d.end());
  return {sum / d.size(), d[d.size() * 95 / 100]};
}

double MaxSurfaceDistance(const BoxRoom& room, const PointCloud& cloud) {
  double worst = 0;
  for (const auto& p : cloud.points) worst = std::max(worst, room.DistanceToSurface(p.cast<double>()));
  return worst;
}

TEST(BackProject, PointsLieOnTheSurfaceWithItsColour) {
  const BoxRoom room;
  const KeyframeDepth kf = room.Render(SmallCamera(), PoseAt({0.1, -0.2, 0.3}, 0.4));
  MappingConfig config;
  config.pixel_stride = 1;
  const PointCloud cloud = BackProjectTrusted(kf, config);
  ASSERT_EQ(cloud.size(), 160u * 120u);  // closed room: every pixel has depth
  ASSERT_EQ(cloud.colors.size(), cloud.size());
  EXPECT_LT(MaxSurfaceDistance(room, cloud), 1e-4);
  // Colours come from the pixel of the point: compare with the scene texture,
  // away from checker edges.
  int agree = 0;
  for (size_t i = 0; i < cloud.size(); ++i) agree += cloud.colors[i] == BoxRoom::Color(cloud.points[i].cast<double>());
  EXPECT_GT(agree, 0.97 * cloud.size());
}

TEST(BackProject, HonoursDistortion) {
  const BoxRoom room;
  // NYU's strong Kinect distortion (k1 0.21, k2 -0.59, k3 0.50) at 160x120.
  const PinholeCamera camera = PinholeCamera::NyuColor().Resized(160, 120);
  ASSERT_TRUE(camera.HasDistortion());
  const Eigen::Isometry3d world_from_cam = PoseAt({0.0, 0.1, 0.0}, -0.3);
  const KeyframeDepth kf = room.Render(camera, world_from_cam);
  MappingConfig config;
  config.pixel_stride = 1;
  const PointCloud cloud = BackProjectTrusted(kf, config);
  ASSERT_EQ(cloud.size(), 160u * 120u);
  EXPECT_LT(MaxSurfaceDistance(room, cloud), 1e-4);
  // Row-major order: point i came from pixel (i % w, i / w); it must project back there.
  const Eigen::Isometry3d cam_from_world = world_from_cam.inverse();
  double worst_px = 0;
  for (size_t i = 0; i < cloud.size(); i += 7) {
    const Eigen::Vector2d pixel = camera.Project(cam_from_world * cloud.points[i].cast<double>());
    worst_px = std::max(worst_px, (pixel - Eigen::Vector2d(i % 160, i / 160)).norm());
  }
  EXPECT_LT(worst_px, 0.01);
}

TEST(BackProject, UntrustedAndOutOfRangePixelsNeverReachTheMap) {
  const BoxRoom room;
  KeyframeDepth kf = room.Render(SmallCamera(), PoseAt({0, 0, 0}, 0.2));
  // Corrupt the right half (untrusted) so any leak lands far from the surface.
  kf.trusted = cv::Mat(kf.depth.size(), CV_8U, cv::Scalar(0));
  kf.trusted(cv::Rect(0, 0, 80, 120)).setTo(255);
  kf.depth(cv::Rect(80, 0, 80, 120)) *= 0.5;
  // And a trusted block beyond max_depth_m.
  kf.depth(cv::Rect(0, 0, 10, 10)).setTo(50.0);
  MappingConfig config;
  config.pixel_stride = 1;
  const PointCloud cloud = BackProjectTrusted(kf, config);
  EXPECT_EQ(cloud.size(), 80u * 120u - 100u);
  EXPECT_LT(MaxSurfaceDistance(room, cloud), 1e-4);

  DenseMap map(config);
  map.AddKeyframe(0, kf);
  const PointCloud fused = map.Cloud();
  ASSERT_GT(fused.size(), 1000u);
  EXPECT_LT(MaxSurfaceDistance(room, fused), 0.01);
  const Eigen::Isometry3d cam_from_world = kf.world_from_cam.inverse();
  for (const auto& p : fused.points) {
    EXPECT_LT(SmallCamera().Project(cam_from_world * p.cast<double>()).x(), 80.5);
  }
}

// A densifier's blend across a depth edge (a ramp from 1 m to 3 m over a few
// pixels) puts points in mid-air; max_depth_step drops exactly those pixels
// and keeps the room's surfaces, even at the box corners.
TEST(BackProject, DepthEdgeFilterDropsFlyingPixelsOnly) {
  const BoxRoom room;
  KeyframeDepth kf = room.Render(SmallCamera(), PoseAt({0, 0, 0}, 0.2));
  MappingConfig config;
  config.pixel_stride = 1;
  const size_t clean = BackProjectTrusted(kf, config).size();
  config.max_depth_step = 0.05;
  const PointCloud filtered_clean = BackProjectTrusted(kf, config);
  EXPECT_GE(filtered_clean.size(), clean * 97 / 100);  // smooth surfaces stay (grazing walls lose ~2 %)
  // Columns 60..67 become a ramp between a near and a far plane.
  for (int v = 0; v < kf.depth.rows; ++v) {
    for (int u = 60; u < 68; ++u) kf.depth.at<float>(v, u) = 1.f + 2.f * (u - 60) / 7.f;
  }
  config.max_depth_step = 0;
  EXPECT_GT(MaxSurfaceDistance(room, BackProjectTrusted(kf, config)), 0.2);
  config.max_depth_step = 0.05;
  const PointCloud filtered = BackProjectTrusted(kf, config);
  EXPECT_LT(filtered.size(), clean - 7u * 120u);
  // What is left of the ramp is only its two ends' columns, which touch the
  // untouched room on one side: everything else lies on the surface.
  const Eigen::Isometry3d cam_from_world = kf.world_from_cam.inverse();
  for (const auto& p : filtered.points) {
    const double u = SmallCamera().Project(cam_from_world * p.cast<double>()).x();
    EXPECT_FALSE(u > 60.5 && u < 66.5) << "ramp pixel at u = " << u;
  }
  config.max_depth_step = -1;
  EXPECT_THROW(config.Check(), Error);
}

// A depth edge the densifier smoothed over 32 columns: each step (under 4 %)
// passes max_depth_step, so the ramp stands in mid-air; the ramp test drops
// it and keeps the room's surfaces. A VGA camera, as the test's reach and
// ramp are meant for (a surface steeper than about 80 degrees counts as a ramp).
TEST(BackProject, RampFilterDropsADepthEdgeSmoothedOverManyPixels) {
  const BoxRoom room;
  const PinholeCamera vga(525, 525, 319.5, 239.5, 640, 480);
  KeyframeDepth kf = room.Render(vga, PoseAt({0, 0, 0}, 0.2));
  MappingConfig config;
  config.pixel_stride = 1;
  config.max_depth_step = 0.05;
  const size_t clean = BackProjectTrusted(kf, config).size();
  config.depth_ramp_reach_px = 8;
  config.max_depth_ramp = 0.1;
  const size_t clean_filtered = BackProjectTrusted(kf, config).size();
  EXPECT_GE(clean_filtered, clean * 95 / 100);  // the sphere's rim and the grazing walls lose 3.5 %
  for (int v = 0; v < kf.depth.rows; ++v) {
    for (int u = 100; u < 132; ++u) kf.depth.at<float>(v, u) = 1.f + (u - 100) / 31.f;
  }
  config.depth_ramp_reach_px = 0;
  EXPECT_GT(MaxSurfaceDistance(room, BackProjectTrusted(kf, config)), 0.2);
  config.depth_ramp_reach_px = 8;
  const PointCloud filtered = BackProjectTrusted(kf, config);
  EXPECT_LT(MaxSurfaceDistance(room, filtered), 1e-3);
  // The ramp goes, with the reach on either side of it, and no more.
  EXPECT_GE(filtered.size(), clean_filtered - (32u + 2 * 8u) * 480u);
  config.depth_ramp_reach_px = -1;
  EXPECT_THROW(config.Check(), Error);
  config.depth_ramp_reach_px = 8;
  config.max_depth_ramp = 0;
  EXPECT_THROW(config.Check(), Error);
}

TEST(BackProject, RejectsMismatchedInputs) {
  const BoxRoom room;
  KeyframeDepth kf = room.Render(SmallCamera(), PoseAt({0, 0, 0}, 0));
  KeyframeDepth bad = kf;
  bad.trusted = cv::Mat(10, 10, CV_8U, cv::Scalar(255));
  EXPECT_THROW(BackProjectTrusted(bad, {}), Error);
  bad = kf;
  bad.depth.convertTo(bad.depth, CV_64F);
  EXPECT_THROW(BackProjectTrusted(bad, {}), Error);
  bad = kf;
  bad.camera = SmallCamera().Resized(80, 60);
  EXPECT_THROW(BackProjectTrusted(bad, {}), Error);
}

std::vector<KeyframeDepth> TrajectoryKeyframes(const BoxRoom& room, int n) {
  std::vector<KeyframeDepth> kfs;
  for (int i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) / std::max(1, n - 1);
    kfs.push_back(room.Render(SmallCamera(), PoseAt({-0.6 + 1.2 * s, 0.1 * s, 0.2 * s}, -0.8 + 1.6 * s)));
  }
  return kfs;
}

TEST(DenseMap, FusesKeyframesAccuratelyWithBoundedMemory) {
  const BoxRoom room;
  const auto kfs = TrajectoryKeyframes(room, 6);
  MappingConfig config;
  config.voxel_size_m = 0.03;
  config.pixel_stride = 1;
  DenseMap map(config);
  for (size_t i = 0; i < kfs.size(); ++i) map.AddKeyframe(static_cast<int64_t>(i), kfs[i]);
  EXPECT_EQ(map.NumKeyframes(), 6u);
  const PointCloud cloud = map.Cloud();
  EXPECT_EQ(cloud.size(), map.NumVoxels());
  EXPECT_LT(cloud.size(), map.NumInputPoints() / 3);  // fusion merged overlapping views
  // Averaging inside a voxel is exact on planes; only voxels across an edge
  // (wall/floor, the sphere's rim) move off the surface, by a fraction of a voxel.
  const auto [mean_m, p95_m] = SurfaceErrorStats(room, cloud);
  EXPECT_LT(mean_m, 0.002);
  EXPECT_LT(p95_m, 0.01);
  EXPECT_LT(MaxSurfaceDistance(room, cloud), 0.03);
  // Seeing the same place again adds no voxels.
  const size_t voxels = map.NumVoxels();
  for (size_t i = 0; i < kfs.size(); ++i) map.AddKeyframe(100 + static_cast<int64_t>(i), kfs[i]);
  EXPECT_LE(map.NumVoxels(), voxels + voxels / 100);
}

TEST(DenseMap, UpdatePosesReStitchesWithRefinedPoses) {
  const BoxRoom room;
  const auto kfs = TrajectoryKeyframes(room, 4);
  DenseMap map;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.05);
  std::map<int64_t, Eigen::Isometry3d> truth;
  for (size_t i = 0; i < kfs.size(); ++i) {
    KeyframeDepth drifted = kfs[i];
    drifted.world_from_cam.translation() += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    drifted.world_from_cam.rotate(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitX()));
    map.AddKeyframe(static_cast<int64_t>(i), drifted);
    truth[static_cast<int64_t>(i)] = kfs[i].world_from_cam;
  }
  EXPECT_GT(MaxSurfaceDistance(room, map.Cloud()), 0.05);
  map.UpdatePoses(truth);
  EXPECT_LT(MaxSurfaceDistance(room, map.Cloud()), 0.01);

  MappingConfig no_keep;
  no_keep.keep_keyframe_clouds = false;
  DenseMap streaming(no_keep);
  streaming.AddKeyframe(0, kfs[0]);
  EXPECT_THROW(streaming.UpdatePoses(truth), Error);
  EXPECT_LT(MaxSurfaceDistance(room, streaming.Cloud()), 0.01);
}

// A monocular map's loop closure rescales keyframes: depth made at 0.8x the
// room's scale, given with depth_scale 1.25 or corrected afterwards by
// UpdatePoses, lands on the room; the scale is relative to the depth as added.
TEST(DenseMap, DepthScaleStretchesKeyframesAboutTheirCamera) {
  const BoxRoom room;
  const auto kfs = TrajectoryKeyframes(room, 4);
  for (const std::string fusion : {"points", "tsdf"}) {
    MappingConfig config;
    config.fusion = fusion;
    DenseMap map(config), given_scaled(config);
    std::map<int64_t, double> scale;
    for (size_t i = 0; i < kfs.size(); ++i) {
      KeyframeDepth shrunk = kfs[i];
      shrunk.depth = kfs[i].depth * 0.8;
      map.AddKeyframe(static_cast<int64_t>(i), shrunk);
      shrunk.depth_scale = 1.25;
      given_scaled.AddKeyframe(static_cast<int64_t>(i), shrunk);
      scale[static_cast<int64_t>(i)] = 1.25;
    }
    EXPECT_GT(MaxSurfaceDistance(room, map.Cloud()), 0.2) << fusion;
    EXPECT_LT(MaxSurfaceDistance(room, given_scaled.Cloud()), 0.03) << fusion;
    map.UpdatePoses({}, scale);
    EXPECT_LT(MaxSurfaceDistance(room, map.Cloud()), 0.03) << fusion;
    map.UpdatePoses({}, scale);  // the same scale again changes nothing
    EXPECT_LT(MaxSurfaceDistance(room, map.Cloud()), 0.03) << fusion;
    EXPECT_THROW(map.UpdatePoses({}, {{0, 0.0}}), Error);
    KeyframeDepth bad = kfs[0];
    bad.depth_scale = -1;
    EXPECT_THROW(map.AddKeyframe(9, bad), Error);
  }
}

TEST(DenseMap, OutlierRemovalDropsIsolatedPoints) {
  const BoxRoom room;
  MappingConfig config;
  config.remove_outliers = true;
  DenseMap map(config);
  KeyframeDepth kf = room.Render(SmallCamera(), PoseAt({0, 0, 0}, 0));
  // Isolated wrong depths (a bad densifier's speckle), 1 pixel in 400.
  std::mt19937 rng(5);
  for (int i = 0; i < 48; ++i) kf.depth.at<float>(rng() % 60 * 2, rng() % 80 * 2) *= 0.6f;
  map.AddKeyframe(0, kf);
  const PointCloud cloud = map.Cloud();
  EXPECT_LT(MaxSurfaceDistance(room, cloud), 0.02);
  config.remove_outliers = false;
  DenseMap raw(config);
  raw.AddKeyframe(0, kf);
  EXPECT_GT(MaxSurfaceDistance(room, raw.Cloud()), 0.2);
  EXPECT_GT(cloud.size(), raw.Cloud().size() * 9 / 10);
}

TEST(MappingConfig, CheckNamesTheBadField) {
  MappingConfig config;
  config.pixel_stride = 0;
  try {
    config.Check();
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("mapping.pixel_stride = 0"), std::string::npos);
  }
  config = MappingConfig();
  config.max_depth_m = 0.05;
  EXPECT_THROW(config.Check(), Error);
  EXPECT_THROW(DenseMap{config}, Error);
  // A 1e-9 m voxel collapsed the map through the voxel keys; a negative one
  // silently meant "no fusion". 0 is the documented "keep every point".
  for (double bad : {1e-9, -1.0, 100.0}) {
    config = MappingConfig();
    config.voxel_size_m = bad;
    EXPECT_THROW(config.Check(), Error) << bad;
  }
  config = MappingConfig();
  config.voxel_size_m = 0;
  EXPECT_NO_THROW(config.Check());
  // The free-space check tests points against the keyframes' own clouds.
  config = MappingConfig();
  config.free_space_max_violations = 5;
  config.keep_keyframe_clouds = false;
  try {
    config.Check();
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("mapping.keep_keyframe_clouds"), std::string::npos)
        << e.what();
  }
  config = MappingConfig();
  config.free_space_tolerance = 1.0;
  EXPECT_THROW(config.Check(), Error);
  config = MappingConfig();
  config.free_space_min_margin_m = -0.1;
  EXPECT_THROW(config.Check(), Error);
  // So does the occlusion check.
  config = MappingConfig();
  config.occluded_max_violations = 3;
  config.keep_keyframe_clouds = false;
  try {
    config.Check();
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("occlusion"), std::string::npos) << e.what();
  }
  config = MappingConfig();
  config.occluded_max_violations = -1;
  EXPECT_THROW(config.Check(), Error);
  // And the redundancy check, whose threshold is a confidence.
  config = MappingConfig();
  config.redundant_below_confidence = 0.25;
  config.keep_keyframe_clouds = false;
  try {
    config.Check();
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("redundant_below_confidence: 0"), std::string::npos)
        << e.what();
  }
  for (const double bad : {-0.1, 1.5}) {
    config = MappingConfig();
    config.redundant_below_confidence = bad;
    EXPECT_THROW(config.Check(), Error) << bad;
  }
}

PointCloud RandomCloud(size_t n, bool normals) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-5, 5);
  PointCloud c;
  for (size_t i = 0; i < n; ++i) {
    c.points.emplace_back(u(rng), u(rng), u(rng));
    c.colors.emplace_back(rng() % 256, rng() % 256, rng() % 256);
    if (normals) c.normals.push_back(Eigen::Vector3f(u(rng), u(rng), u(rng)).normalized());
  }
  return c;
}

void ExpectSameCloud(const PointCloud& a, const PointCloud& b, float tol) {
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.colors.size(), b.colors.size());
  ASSERT_EQ(a.normals.size(), b.normals.size());
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_LE((a.points[i] - b.points[i]).cwiseAbs().maxCoeff(), tol) << i;
    ASSERT_EQ(a.colors[i], b.colors[i]) << i;
    if (a.HasNormals()) ASSERT_LE((a.normals[i] - b.normals[i]).cwiseAbs().maxCoeff(), 1e-6f);
  }
}

TEST(Ply, RoundTripBinaryAndAscii) {
  const std::string dir = testing::MakeTempDir();
  for (bool normals : {false, true}) {
    const PointCloud cloud = RandomCloud(70000, normals);  // > one write chunk
    PlyWriteOptions options;
    WritePly(dir + "/b.ply", cloud, options);
    ExpectSameCloud(cloud, ReadPly(dir + "/b.ply"), 0.f);  // binary: bit exact
    EXPECT_EQ(std::filesystem::file_size(dir + "/b.ply"),
              ReadTextFile(dir + "/b.ply").find("end_header\n") + 11 + cloud.size() * (normals ? 27 : 15));
    options.binary = false;
    WritePly(dir + "/a.ply", cloud, options);
    EXPECT_EQ(ReadTextFile(dir + "/a.ply").find("format ascii 1.0"), 4u);
    ExpectSameCloud(cloud, ReadPly(dir + "/a.ply"), 1e-6f);
  }
  WritePly(dir + "/empty.ply", PointCloud());
  EXPECT_TRUE(ReadPly(dir + "/empty.ply").empty());
}

TEST(Ply, PclReadsOurFiles) {
  const std::string dir = testing::MakeTempDir();
  const PointCloud cloud = RandomCloud(1000, false);
  for (bool binary : {true, false}) {
    PlyWriteOptions options;
    options.binary = binary;
    WritePly(dir + "/m.ply", cloud, options);
    pcl::PointCloud<pcl::PointXYZRGB> pcl_cloud;
    ASSERT_EQ(pcl::io::loadPLYFile(dir + "/m.ply", pcl_cloud), 0);
    ASSERT_EQ(pcl_cloud.size(), cloud.size());
    for (size_t i = 0; i < cloud.size(); ++i) {
      EXPECT_NEAR(pcl_cloud[i].x, cloud.points[i].x(), 1e-5);
      EXPECT_NEAR(pcl_cloud[i].z, cloud.points[i].z(), 1e-5);
      EXPECT_EQ(pcl_cloud[i].r, cloud.colors[i][0]);
      EXPECT_EQ(pcl_cloud[i].g, cloud.colors[i][1]);
      EXPECT_EQ(pcl_cloud[i].b, cloud.colors[i][2]);
    }
  }
  // And we read PCL's own binary PLY.
  pcl::PointCloud<pcl::PointXYZRGB> pcl_cloud;
  for (size_t i = 0; i < 10; ++i) {
    pcl::PointXYZRGB p;
    p.x = i;
    p.y = 2.0f * i;
    p.z = -1.0f;
    p.r = 10 * i;
    p.g = 1;
    p.b = 2;
    pcl_cloud.push_back(p);
  }
  ASSERT_EQ(pcl::io::savePLYFileBinary(dir + "/pcl.ply", pcl_cloud), 0);
  const PointCloud ours = ReadPly(dir + "/pcl.ply");
  ASSERT_EQ(ours.size(), 10u);
  ASSERT_TRUE(ours.HasColors());
  EXPECT_FLOAT_EQ(ours.points[7].y(), 14.f);
  EXPECT_EQ(ours.colors[7][0], 70);
}

TEST(Ply, InterruptedWriteLeavesNoHalfWrittenFile) {
  const std::string dir = testing::MakeTempDir();
  const PointCloud small = RandomCloud(10, false);
  WritePly(dir + "/map.ply", small);
  const std::string before = ReadTextFile(dir + "/map.ply");
  PlyWriteOptions options;
  int calls = 0;
  options.on_progress = [&](size_t written) {
    ++calls;
    if (written >= 65536) throw std::runtime_error("interrupted");
  };
  EXPECT_THROW(WritePly(dir + "/map.ply", RandomCloud(200000, false), options), std::runtime_error);
  EXPECT_THROW(WritePly(dir + "/new.ply", RandomCloud(200000, false), options), std::runtime_error);
  EXPECT_EQ(calls, 2);
  EXPECT_EQ(ReadTextFile(dir + "/map.ply"), before);  // the old map is intact
  EXPECT_FALSE(FileExists(dir + "/new.ply"));
  EXPECT_EQ(ListDirectory(dir), std::vector<std::string>{"map.ply"});  // no temporary left
}

TEST(Ply, BadFilesGiveClearErrors) {
  const std::string dir = testing::MakeTempDir();
  WritePly(dir + "/m.ply", RandomCloud(100, false));
  std::string bytes = ReadTextFile(dir + "/m.ply");
  AtomicWriteText(dir + "/trunc.ply", bytes.substr(0, bytes.size() - 20));
  AtomicWriteText(dir + "/nohdr.ply", "ply\nformat ascii 1.0\nelement vertex 3\n");
  AtomicWriteText(dir + "/notply.ply", "hello\n");
  const auto message = [](const std::string& path) {
    try {
      ReadPly(path);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(dir + "/trunc.ply").find("trunc.ply: truncated"), std::string::npos);
  EXPECT_NE(message(dir + "/nohdr.ply").find("end_header"), std::string::npos);
  EXPECT_NE(message(dir + "/notply.ply").find("not a PLY"), std::string::npos);
  EXPECT_NE(message(dir + "/missing.ply").find("missing.ply"), std::string::npos);
}

PointCloud PlaneGrid(double z, double step, double half) {
  PointCloud c;
  for (double x = -half; x <= half + 1e-9; x += step)
    for (double y = -half; y <= half + 1e-9; y += step) c.points.emplace_back(x, y, z);
  return c;
}

TEST(EvaluateMap, DistancesAndCompletenessOfKnownClouds) {
  const PointCloud gt = PlaneGrid(0, 0.005, 1.0);
  const PointCloud shifted = PlaneGrid(0.03, 0.02, 1.0);
  MapAccuracy acc = EvaluateMap(shifted, gt, 0.05);
  EXPECT_NEAR(acc.median_m, 0.03, 1e-4);
  EXPECT_NEAR(acc.mean_m, 0.03, 1e-4);
  EXPECT_NEAR(acc.completeness, 1.0, 1e-9);
  EXPECT_EQ(acc.map_points, shifted.size());
  // Threshold below the offset: nothing of the GT is covered.
  EXPECT_NEAR(EvaluateMap(shifted, gt, 0.02).completeness, 0.0, 1e-9);
  // Half of the GT mapped (x < 0), exactly on the surface.
  PointCloud half;
  for (const auto& p : PlaneGrid(0, 0.01, 1.0).points)
    if (p.x() < -1e-6) half.points.push_back(p);
  acc = EvaluateMap(half, gt, 0.05);
  EXPECT_LT(acc.median_m, 1e-6);
  EXPECT_NEAR(acc.completeness, 0.5 + 0.05 / 2.0, 0.01);  // + the 5 cm band
  EXPECT_NEAR(acc.precision, 1.0, 1e-9);
  EXPECT_EQ(EvaluateMap(PointCloud(), gt).completeness, 0.0);
  // Precision: a quarter of the map 20 cm off the surface.
  PointCloud spray = half;
  const size_t num_on = spray.size();
  for (size_t i = 0; i < num_on / 3; ++i) {
    const Eigen::Vector3f off_surface = spray.points[i] + Eigen::Vector3f(0, 0, 0.2f);
    spray.points.push_back(off_surface);
  }
  acc = EvaluateMap(spray, gt, 0.05);
  EXPECT_NEAR(acc.precision, static_cast<double>(num_on) / spray.size(), 1e-9);
  EXPECT_NEAR(acc.completeness, 0.5 + 0.05 / 2.0, 0.01);  // unchanged by the stray points
  // Points on the surface between coarse GT samples are on it (point-to-plane),
  // not 0.7 spacing away; and a point beyond the GT patch keeps its NN distance.
  const PointCloud coarse = PlaneGrid(0, 0.02, 1.0);
  PointCloud between;
  for (double x = -0.5; x < 0.5; x += 0.1) between.points.emplace_back(x + 0.01, 0.31, 0.0);
  EXPECT_LT(EvaluateMap(between, coarse).median_m, 1e-6);
  PointCloud beyond;
  beyond.points.emplace_back(1.3f, 0.f, 0.f);
  EXPECT_NEAR(EvaluateMap(beyond, coarse).median_m, 0.3, 1e-5);
}

TEST(VoxelDownsample, OnePointPerOccupiedVoxel) {
  const PointCloud grid = PlaneGrid(0.001, 0.01, 0.495);  // 100 x 100 points in 1 m^2
  const PointCloud down = VoxelDownsample(grid, 0.1);
  EXPECT_EQ(down.size(), 100u);
  for (const auto& p : down.points) EXPECT_NEAR(p.z(), 0.001, 1e-6);
}

TEST(VoxelDownsample, MatchesABruteForceAverageOverManyVoxels) {
  // Enough voxels to grow the grid's hash table many times, with negative and
  // positive coordinates; compared with an independent per-voxel average.
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> coord(-3.f, 3.f);
  std::uniform_int_distribution<int> channel(0, 255);
  PointCloud cloud;
  for (int i = 0; i < 200000; ++i) {
    cloud.points.emplace_back(coord(rng), coord(rng), 0.5f * coord(rng));
    cloud.colors.emplace_back(channel(rng), channel(rng), channel(rng));
  }
  const double voxel = 0.05;
  struct Sum {
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), c = Eigen::Vector3d::Zero();
    int n = 0;
  };
  std::map<std::tuple<int, int, int>, Sum> expected;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    const auto key = std::make_tuple(static_cast<int>(std::floor(p.x() * (1 / voxel))),
                                     static_cast<int>(std::floor(p.y() * (1 / voxel))),
                                     static_cast<int>(std::floor(p.z() * (1 / voxel))));
    Sum& s = expected[key];
    s.p += p.cast<double>();
    s.c += Eigen::Vector3d(cloud.colors[i][0], cloud.colors[i][1], cloud.colors[i][2]);
    ++s.n;
  }
  const PointCloud down = VoxelDownsample(cloud, voxel);
  ASSERT_EQ(down.size(), expected.size());
  ASSERT_GT(down.size(), 100000u);
  size_t matched = 0;
  for (size_t i = 0; i < down.size(); ++i) {
    const Eigen::Vector3f& p = down.points[i];
    // A voxel's mean lies inside it, so its key is the voxel's.
    auto it = expected.find(std::make_tuple(static_cast<int>(std::floor(p.x() * (1 / voxel))),
                                            static_cast<int>(std::floor(p.y() * (1 / voxel))),
                                            static_cast<int>(std::floor(p.z() * (1 / voxel)))));
    ASSERT_NE(it, expected.end()) << i;
    const Eigen::Vector3d mean = it->second.p / it->second.n;
    const Eigen::Vector3d color = it->second.c / it->second.n;
    EXPECT_LT((p.cast<double>() - mean).norm(), 1e-5);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(down.colors[i][k], color[k], 0.5 + 1e-9);
    matched += it->second.n > 0;
    it->second.n = 0;  // each voxel exactly once
  }
  EXPECT_EQ(matched, expected.size());
}

TEST(RenderMapViews, ShowsTheMapFromAboveAndInPerspective) {
  const BoxRoom room;
  DenseMap map;
  std::vector<Eigen::Vector3d> centres;
  for (const auto& kf : TrajectoryKeyframes(room, 5)) {
    map.AddKeyframe(static_cast<int64_t>(centres.size()), kf);
    centres.push_back(kf.world_from_cam.translation());
  }
  MapViewOptions options;
  options.up = -Eigen::Vector3d::UnitY();  // camera y points down
  options.trajectory = centres;
  const cv::Mat views = RenderMapViews(map.Cloud(), options);
  ASSERT_EQ(views.type(), CV_8UC3);
  ASSERT_EQ(views.cols, 2 * options.width);
  for (int half = 0; half < 2; ++half) {
    const cv::Mat view = views(cv::Rect(half * options.width, 0, options.width, options.height));
    cv::Mat diff;
    cv::absdiff(view, cv::Scalar(30, 30, 36), diff);
    cv::Mat grey;
    cv::transform(diff, grey, cv::Matx13f(1, 1, 1));
    EXPECT_GT(cv::countNonZero(grey > 0), 0.15 * view.total()) << "view " << half;
  }
  WriteImage(testing::MakeTempDir() + "/views.png", views);
  EXPECT_EQ(RenderMapViews(PointCloud()).cols, 1600);
}

TEST(RenderMapViews, ShowsTheMeshBelowThePointsWhenThereIsOne) {
  const BoxRoom room;
  MappingConfig config;
  config.fusion = "tsdf";
  DenseMap map(config);
  std::vector<Eigen::Vector3d> centres;
  for (const auto& kf : TrajectoryKeyframes(room, 5)) {
    map.AddKeyframe(static_cast<int64_t>(centres.size()), kf);
    centres.push_back(kf.world_from_cam.translation());
  }
  const TriangleMesh mesh = map.Mesh();
  ASSERT_FALSE(mesh.empty());
  MapViewOptions options;
  options.up = -Eigen::Vector3d::UnitY();
  options.trajectory = centres;
  const cv::Mat views = RenderMapViews(map.Cloud(), mesh, options);
  if (const char* keep = std::getenv("S2D_KEEP_VIEWS")) WriteImage(keep, views);
  ASSERT_EQ(views.cols, 2 * options.width);
  ASSERT_EQ(views.rows, 2 * options.height);  // points above, mesh below
  const auto covered = [&](int row, int half) {
    const cv::Mat view = views(cv::Rect(half * options.width, row * options.height, options.width,
                                        options.height));
    cv::Mat diff, grey;
    cv::absdiff(view, cv::Scalar(30, 30, 36), diff);
    cv::transform(diff, grey, cv::Matx13f(1, 1, 1));
    return cv::countNonZero(grey > 0) / static_cast<double>(view.total());
  };
  // Top-down, walls seen edge-on have no area as triangles (splats give them
  // a width), so only the floor and the pillar's top remain.
  EXPECT_GT(covered(1, 0), 0.05);
  // In perspective the mesh covers what the points cover (measured 0.99x).
  EXPECT_GT(covered(1, 1), 0.15);
  EXPECT_GE(covered(1, 1), 0.9 * covered(0, 1));
  cv::Mat diff;
  cv::absdiff(views.rowRange(0, options.height), views.rowRange(options.height, 2 * options.height), diff);
  EXPECT_GT(cv::countNonZero(diff.reshape(1) > 20), 0.05 * diff.total());  // not a copy of the points
  // Without a mesh (points fusion) the picture keeps its one row.
  EXPECT_EQ(RenderMapViews(map.Cloud(), TriangleMesh{}, options).rows, options.height);
}

}  // namespace
}  // namespace s2d
