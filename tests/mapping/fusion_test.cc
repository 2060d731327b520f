// TSDF fusion: averaging noisy keyframes, the multi-view consistency check,
// re-fusion with refined poses, and the mesh PLY; the points fusion's
// free-space, occlusion and redundancy checks.
#include <algorithm>
#include <filesystem>
#include <map>
#include <random>

#include <gtest/gtest.h>
#include <pcl/PolygonMesh.h>
#include <pcl/io/ply_io.h>

#include "s2d/core/error.h"
#include "s2d/mapping/dense_map.h"
#include "test_scene.h"
#include "testing/testing.h"

namespace s2d {
namespace {

using testing::BoxRoom;
using testing::PoseAt;

PinholeCamera Camera() { return PinholeCamera(130, 130, 79.5, 59.5, 160, 120); }

std::vector<KeyframeDepth> Keyframes(const BoxRoom& room, int n) {
  std::vector<KeyframeDepth> kfs;
  for (int i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) / std::max(1, n - 1);
    kfs.push_back(room.Render(Camera(), PoseAt({-0.5 + 1.0 * s, 0.1 * s, 0.2 * s}, -0.5 + 1.0 * s)));
  }
  return kfs;
}

// Independent Gaussian depth noise per pixel (a densifier's error, roughly).
KeyframeDepth WithNoise(KeyframeDepth kf, double sigma_m, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.f, static_cast<float>(sigma_m));
  kf.depth = kf.depth.clone();
  for (int v = 0; v < kf.depth.rows; ++v)
    for (int u = 0; u < kf.depth.cols; ++u)
      if (kf.depth.at<float>(v, u) > 0) kf.depth.at<float>(v, u) += noise(rng);
  return kf;
}

std::vector<double> Distances(const BoxRoom& room, const std::vector<Eigen::Vector3f>& points) {
  std::vector<double> d;
  for (const auto& p : points) d.push_back(room.DistanceToSurface(p.cast<double>()));
  std::sort(d.begin(), d.end());
  return d;
}
double Quantile(const std::vector<double>& sorted, double q) {
  return sorted.empty() ? 0 : sorted[std::min(sorted.size() - 1, static_cast<size_t>(q * sorted.size()))];
}

MappingConfig Tsdf() {
  MappingConfig c;
  c.fusion = "tsdf";
  c.voxel_size_m = 0.02;
  c.truncation_m = 0.1;
  c.consistency_tolerance_m = 0.05;
  c.pixel_stride = 1;
  return c;
}

TEST(TsdfFusion, ExactDepthGivesAMeshOnTheSurfaceFacingTheCameras) {
  const BoxRoom room;
  const auto kfs = Keyframes(room, 4);
  DenseMap map(Tsdf());
  for (size_t i = 0; i < kfs.size(); ++i) map.AddKeyframe(static_cast<int64_t>(i), kfs[i]);
  const TriangleMesh mesh = map.Mesh();
  ASSERT_GT(mesh.triangles.size(), 5000u);
  ASSERT_EQ(mesh.colors.size(), mesh.vertices.size());
  const auto d = Distances(room, mesh.vertices);
  EXPECT_LT(Quantile(d, 0.5), 0.004);
  EXPECT_LT(Quantile(d, 0.95), 0.015);
  // Triangles face free space: towards the cameras (all of them are inside the room).
  size_t facing = 0;
  const Eigen::Vector3f eye = kfs[1].world_from_cam.translation().cast<float>();
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3f a = mesh.vertices[t[0]], b = mesh.vertices[t[1]], c = mesh.vertices[t[2]];
    facing += (b - a).cross(c - a).dot(eye - a) > 0;
  }
  EXPECT_GT(facing, mesh.triangles.size() * 95 / 100);
  // The cloud of a tsdf map is the mesh's vertices.
  EXPECT_EQ(map.Cloud().size(), mesh.vertices.size());
}

TEST(TsdfFusion, NoisyDepthFusedBeatsSingleKeyframeStitching) {
  // A densifier's error, roughly: per keyframe a wrong scale (3 %, i.e. 6 to 12 cm
  // at these depths, the same over the whole image) plus 1 cm per-pixel noise.
  const BoxRoom room;
  const auto clean = Keyframes(room, 12);
  std::mt19937 rng(7);
  std::normal_distribution<float> scale_error(0.f, 0.03f);
  std::vector<KeyframeDepth> noisy;
  for (size_t i = 0; i < clean.size(); ++i) {
    KeyframeDepth kf = WithNoise(clean[i], 0.01, 10 + i);
    kf.depth *= 1 + scale_error(rng);
    noisy.push_back(kf);
  }
  MappingConfig points;  // today's stitching: each keyframe's points enter as they are
  points.voxel_size_m = 0.02;
  points.pixel_stride = 1;
  MappingConfig tsdf = Tsdf();
  tsdf.truncation_m = 0.3;  // wider than the keyframes' disagreement, so they are averaged
  tsdf.consistency_tolerance_m = 0.15;
  DenseMap stitched(points), fused(tsdf);
  for (size_t i = 0; i < noisy.size(); ++i) {
    stitched.AddKeyframe(static_cast<int64_t>(i), noisy[i]);
    fused.AddKeyframe(static_cast<int64_t>(i), noisy[i]);
  }
  const auto d_stitched = Distances(room, stitched.Cloud().points);
  const auto d_fused = Distances(room, fused.Cloud().points);
  ASSERT_GT(d_fused.size(), 50000u);
  const double median_stitched = Quantile(d_stitched, 0.5), median_fused = Quantile(d_fused, 0.5);
  const double p90_stitched = Quantile(d_stitched, 0.9), p90_fused = Quantile(d_fused, 0.9);
  std::printf("12 noisy keyframes: distance to the surface, median %.4f m stitched, %.4f m tsdf; "
              "p90 %.4f vs %.4f m\n",
              median_stitched, median_fused, p90_stitched, p90_fused);
  EXPECT_GT(median_stitched, 0.03);  // the keyframes' errors show in the stitched map
  EXPECT_LT(median_fused, 0.5 * median_stitched);
  EXPECT_LT(p90_fused, 0.4 * p90_stitched);
  EXPECT_LT(p90_fused, 0.045);
}

TEST(TsdfFusion, ConsistencyCheckRemovesAnInjectedOutlierKeyframe) {
  const BoxRoom room;
  auto kfs = Keyframes(room, 6);
  // A keyframe whose depth is 30 % too far (a densifier fooled by a wrong
  // scale): its surface lies behind the true walls, where no other keyframe looks.
  KeyframeDepth outlier = kfs[2];
  const cv::Mat too_far = kfs[2].depth * 1.3;  // a new buffer: kfs[2] keeps its depth
  outlier.depth = too_far;
  kfs.push_back(outlier);
  for (int min_keyframes : {1, 2}) {
    MappingConfig c = Tsdf();
    c.min_keyframes = min_keyframes;
    DenseMap map(c);
    for (size_t i = 0; i < kfs.size(); ++i) map.AddKeyframe(static_cast<int64_t>(i), kfs[i]);
    const auto d = Distances(room, map.Cloud().points);
    ASSERT_FALSE(d.empty());
    const size_t far = d.end() - std::upper_bound(d.begin(), d.end(), 0.1);
    if (min_keyframes == 1) {
      EXPECT_GT(far, 2000u) << "the outlier's surface is in the unchecked map";
    } else {
      EXPECT_EQ(far, 0u) << "the consistency check left points of the outlier keyframe";
      EXPECT_LT(Quantile(d, 0.95), 0.015);
    }
  }
}

MappingConfig PointsWithChecks(int free_space_votes, int occluded_votes) {
  MappingConfig c;
  c.voxel_size_m = 0.02;
  c.pixel_stride = 1;
  c.free_space_max_violations = free_space_votes;
  c.free_space_tolerance = 0.1;
  c.occluded_max_violations = occluded_votes;
  return c;
}

// Six keyframes of the box room, each trusting the middle of its image only
// (a hull), so that each sees part of what the others map; with
// `wrong_depth` != 1, a seventh: keyframe 2 again with its depth times that.
std::vector<KeyframeDepth> RoomWithAWrongKeyframe(const BoxRoom& room, double wrong_depth) {
  std::vector<KeyframeDepth> kfs = Keyframes(room, 6);
  for (KeyframeDepth& kf : kfs) {
    kf.trusted = cv::Mat(kf.depth.size(), CV_8U, cv::Scalar(0));
    kf.trusted(cv::Rect(kf.depth.cols / 5, kf.depth.rows / 5, 3 * kf.depth.cols / 5,
                        3 * kf.depth.rows / 5)) = 255;
  }
  if (wrong_depth != 1) {
    KeyframeDepth wrong = kfs[2];
    const cv::Mat scaled = kfs[2].depth * wrong_depth;
    wrong.depth = scaled;
    kfs.push_back(wrong);
  }
  return kfs;
}

// The map's points within 2 cm of the room's surface and those more than 10 cm off it.
struct NearAndFar {
  size_t near = 0, far = 0;
};
NearAndFar MapPoints(const BoxRoom& room, const std::vector<KeyframeDepth>& kfs,
                     const MappingConfig& config) {
  DenseMap map(config);
  for (size_t i = 0; i < kfs.size(); ++i) map.AddKeyframe(static_cast<int64_t>(i), kfs[i]);
  const auto d = Distances(room, map.Cloud().points);
  NearAndFar n;
  n.near = std::upper_bound(d.begin(), d.end(), 0.02) - d.begin();
  n.far = d.end() - std::upper_bound(d.begin(), d.end(), 0.1);
  return n;
}

TEST(PointsFusion, FreeSpaceCheckDropsAKeyframeFloatingInFrontOfTheWalls) {
  // A keyframe whose depth is 30 % too near: its surface floats in the room,
  // where the other keyframes see through to the walls.
  const BoxRoom room;
  const auto kfs = RoomWithAWrongKeyframe(room, 0.7);
  const NearAndFar unchecked = MapPoints(room, kfs, PointsWithChecks(0, 0));
  const NearAndFar checked = MapPoints(room, kfs, PointsWithChecks(2, 0));
  EXPECT_GT(unchecked.far, 4000u) << "the floating keyframe is in the unchecked map";
  // What is left of it lies where fewer than 2 other keyframes look.
  EXPECT_LT(checked.far, 0.15 * unchecked.far) << "the free-space check left the floating keyframe";
  EXPECT_GT(checked.near, 0.97 * unchecked.near) << "the check also removed the true surface";
}

TEST(PointsFusion, FreeSpaceCheckKeepsTheWallsOneWrongKeyframeSeesPast) {
  // One keyframe 30 % too far sees "through" every true wall in its view; one
  // vote must not remove them.
  const BoxRoom room;
  const size_t near_clean = MapPoints(room, Keyframes(room, 6), PointsWithChecks(0, 0)).near;
  std::vector<KeyframeDepth> kfs = Keyframes(room, 6);
  KeyframeDepth outlier = kfs[2];
  const cv::Mat too_far = kfs[2].depth * 1.3;
  outlier.depth = too_far;
  kfs.push_back(outlier);
  EXPECT_LT(MapPoints(room, kfs, PointsWithChecks(1, 0)).near, 0.8 * near_clean)
      << "a single vote should remove the walls it sees past";
  EXPECT_GT(MapPoints(room, kfs, PointsWithChecks(2, 0)).near, 0.97 * near_clean);
}

TEST(PointsFusion, OcclusionCheckDropsAKeyframeBehindTheWalls) {
  // A keyframe whose depth is 30 % too far: its rays pass through the walls
  // that the other keyframes map, and its surface lies behind them, where
  // no other keyframe can see past the walls to contradict it.
  const BoxRoom room;
  const auto kfs = RoomWithAWrongKeyframe(room, 1.3);
  const NearAndFar unchecked = MapPoints(room, kfs, PointsWithChecks(0, 0));
  const NearAndFar checked = MapPoints(room, kfs, PointsWithChecks(0, 2));
  EXPECT_GT(unchecked.far, 4000u) << "the keyframe behind the walls is in the unchecked map";
  EXPECT_LT(checked.far, 0.15 * unchecked.far)
      << "the occlusion check left the keyframe behind the walls";
  EXPECT_GT(checked.near, 0.97 * unchecked.near) << "the check also removed the true surface";
}

TEST(PointsFusion, OcclusionCheckKeepsTheWallsOneKeyframeFloatsInFrontOf) {
  // One keyframe 30 % too near puts a surface in front of the walls that the
  // others see; its one vote must not remove them.
  const BoxRoom room;
  const size_t near_clean =
      MapPoints(room, RoomWithAWrongKeyframe(room, 1), PointsWithChecks(0, 0)).near;
  const auto kfs = RoomWithAWrongKeyframe(room, 0.7);
  EXPECT_LT(MapPoints(room, kfs, PointsWithChecks(0, 1)).near, 0.8 * near_clean)
      << "a single vote should remove the walls behind it";
  EXPECT_GT(MapPoints(room, kfs, PointsWithChecks(0, 2)).near, 0.97 * near_clean);
  // With the free-space check on, the floating keyframe's points are gone
  // before they can block anything: even one vote keeps the walls.
  const NearAndFar both = MapPoints(room, kfs, PointsWithChecks(2, 1));
  EXPECT_GT(both.near, 0.97 * near_clean);
  EXPECT_LT(both.far, 1000u);
}

TEST(PointsFusion, RedundancyCheckDropsTheLessConfidentCopyOfAPlace) {
  // Keyframe 2 again, 6 % too far and unsure (confidence 0.1) where the
  // others are sure (0.9): within the free-space tolerance, so only the
  // redundancy check can tell which copy of the walls to keep.
  const BoxRoom room;
  std::vector<KeyframeDepth> kfs = RoomWithAWrongKeyframe(room, 1.06);
  for (KeyframeDepth& kf : kfs) kf.confidence = cv::Mat(kf.depth.size(), CV_32F, cv::Scalar(0.9));
  kfs.back().confidence = cv::Mat(kfs.back().depth.size(), CV_32F, cv::Scalar(0.1));
  MappingConfig redundancy = PointsWithChecks(0, 0);
  redundancy.redundant_below_confidence = 0.25;
  const NearAndFar unchecked = MapPoints(room, kfs, PointsWithChecks(0, 0));
  const NearAndFar checked = MapPoints(room, kfs, redundancy);
  EXPECT_GT(unchecked.far, 2000u) << "the unsure copy is in the unchecked map";
  EXPECT_LT(checked.far, 0.1 * unchecked.far) << "the redundancy check kept the unsure copy";
  EXPECT_GT(checked.near, 0.99 * unchecked.near) << "the check also removed the sure walls";
  // Alone, or beside keyframes no more sure than itself, it keeps every point.
  const std::vector<KeyframeDepth> alone = {kfs.back()};
  EXPECT_EQ(MapPoints(room, alone, redundancy).far,
            MapPoints(room, alone, PointsWithChecks(0, 0)).far);
  for (KeyframeDepth& kf : kfs) kf.confidence = kfs.back().confidence;
  EXPECT_EQ(MapPoints(room, kfs, redundancy).far, unchecked.far);
}

TEST(TsdfFusion, UpdatePosesReFusesWithRefinedPoses) {
  const BoxRoom room;
  const auto kfs = Keyframes(room, 5);
  DenseMap map(Tsdf());
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.05);
  std::map<int64_t, Eigen::Isometry3d> truth;
  for (size_t i = 0; i < kfs.size(); ++i) {
    KeyframeDepth drifted = kfs[i];
    drifted.world_from_cam.translation() += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    drifted.world_from_cam.rotate(Eigen::AngleAxisd(0.04, Eigen::Vector3d::UnitX()));
    map.AddKeyframe(static_cast<int64_t>(i), drifted);
    truth[static_cast<int64_t>(i)] = kfs[i].world_from_cam;
  }
  const auto before = Distances(room, map.Cloud().points);
  map.UpdatePoses(truth);
  const auto after = Distances(room, map.Cloud().points);
  EXPECT_GT(Quantile(before, 0.9), 0.03);
  EXPECT_LT(Quantile(after, 0.9), 0.01);
  EXPECT_GT(after.size(), before.size());  // the keyframes agree again
}

TEST(PointsFusion, MeshBesideThePointsMapFollowsRefinedPoses) {
  // mapping.mesh: the points map stays what it is without the mesh, and a TSDF
  // fused beside it gives a surface, which UpdatePoses re-fuses with the points.
  const BoxRoom room;
  const auto kfs = Keyframes(room, 5);
  MappingConfig plain;
  plain.voxel_size_m = 0.02;
  plain.pixel_stride = 1;
  MappingConfig with_mesh = plain;
  with_mesh.mesh = true;
  with_mesh.truncation_m = 0.1;
  with_mesh.consistency_tolerance_m = 0.05;
  DenseMap points(plain), both(with_mesh);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.05);
  std::map<int64_t, Eigen::Isometry3d> truth;
  for (size_t i = 0; i < kfs.size(); ++i) {
    KeyframeDepth drifted = kfs[i];
    drifted.world_from_cam.translation() += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    points.AddKeyframe(static_cast<int64_t>(i), drifted);
    both.AddKeyframe(static_cast<int64_t>(i), drifted);
    truth[static_cast<int64_t>(i)] = kfs[i].world_from_cam;
  }
  EXPECT_TRUE(points.Mesh().empty());
  ASSERT_EQ(both.Cloud().size(), points.Cloud().size());
  EXPECT_EQ(both.Cloud().points.front(), points.Cloud().points.front());
  EXPECT_EQ(both.NumVoxels(), points.NumVoxels());  // the points map's voxels, not the TSDF's
  const auto mesh_before = Distances(room, both.Mesh().vertices);
  both.UpdatePoses(truth);
  const TriangleMesh mesh = both.Mesh();
  ASSERT_GT(mesh.triangles.size(), 5000u);
  const auto mesh_after = Distances(room, mesh.vertices);
  const auto cloud_after = Distances(room, both.Cloud().points);
  std::printf("mesh vertices to the surface, p90: %.4f m drifted (%zu), %.4f m refined (%zu)\n",
              Quantile(mesh_before, 0.9), mesh_before.size(), Quantile(mesh_after, 0.9),
              mesh_after.size());
  // Drifted keyframes disagree: the consistency check leaves less of a worse mesh.
  EXPECT_GT(Quantile(mesh_before, 0.9), 1.5 * Quantile(mesh_after, 0.9));
  EXPECT_GT(mesh_after.size(), mesh_before.size());
  EXPECT_LT(Quantile(mesh_after, 0.5), 0.004);
  EXPECT_LT(Quantile(mesh_after, 0.9), 0.01);
  EXPECT_LT(Quantile(cloud_after, 0.9), 0.01);
  // A mesh needs a voxel size; the error names the field and the reason.
  with_mesh.voxel_size_m = 0;
  try {
    with_mesh.Check();
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("mesh"), std::string::npos) << e.what();
  }
}

TEST(PointsFusion, ReAddingAKeyframeReplacesItInThePointsAndTheMesh) {
  // A keyframe added again under its id (a host that densified it anew)
  // replaces its first contribution in both maps, as if it had come once.
  const BoxRoom room;
  const auto kfs = Keyframes(room, 4);
  MappingConfig config;
  config.voxel_size_m = 0.02;
  config.pixel_stride = 1;
  config.mesh = true;
  config.truncation_m = 0.1;
  config.consistency_tolerance_m = 0.05;
  DenseMap once(config), twice(config);
  KeyframeDepth wrong = kfs[1];
  const cv::Mat too_far = kfs[1].depth * 1.3;
  wrong.depth = too_far;
  twice.AddKeyframe(1, wrong);
  for (size_t i = 0; i < kfs.size(); ++i) {
    once.AddKeyframe(static_cast<int64_t>(i), kfs[i]);
    twice.AddKeyframe(static_cast<int64_t>(i), kfs[i]);
  }
  EXPECT_EQ(twice.NumKeyframes(), 4u);
  EXPECT_EQ(twice.Cloud().size(), once.Cloud().size());
  EXPECT_EQ(twice.Mesh().triangles.size(), once.Mesh().triangles.size());
  EXPECT_LT(Quantile(Distances(room, twice.Cloud().points), 0.99), 0.01);
}

TEST(TsdfFusion, ConfidenceWeightsTheAverage) {
  const BoxRoom room;
  // The same view twice, looking along +z at the far wall (z = 4): once right
  // (confidence 1), once 6 cm too far (confidence 1/3, inside the truncation
  // band): the surface sits at the weighted mean, 1.5 cm behind the wall.
  const KeyframeDepth right = room.Render(Camera(), PoseAt({0, 0, 0}, 0));
  KeyframeDepth wrong = right;
  const cv::Mat too_far = right.depth + 0.06;  // a new buffer: `right` keeps its depth
  wrong.depth = too_far;
  wrong.confidence = cv::Mat(wrong.depth.size(), CV_32F, cv::Scalar(1.0 / 3));
  MappingConfig c = Tsdf();
  c.min_keyframes = 1;  // weighting only: the two views are 6 cm apart
  DenseMap map(c);
  map.AddKeyframe(0, right);
  map.AddKeyframe(1, wrong);
  const PointCloud cloud = map.Cloud();
  std::vector<double> z;
  for (const auto& p : cloud.points)
    if (std::abs(p.x()) < 0.3f && std::abs(p.y()) < 0.3f && p.z() > 3.5f) z.push_back(p.z());
  ASSERT_GT(z.size(), 50u);
  std::sort(z.begin(), z.end());
  EXPECT_NEAR(z[z.size() / 2], 4.0 + 0.015, 0.004);
}

TEST(TsdfFusion, ConfigCheckNamesTheBadField) {
  MappingConfig c = Tsdf();
  c.fusion = "voxels";
  EXPECT_THROW(c.Check(), Error);
  c = Tsdf();
  c.truncation_m = 0.01;  // below the voxel
  try {
    c.Check();
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("truncation_m"), std::string::npos) << e.what();
  }
  c = Tsdf();
  c.consistency_tolerance_m = 0.2;
  EXPECT_THROW(c.Check(), Error);
  c = Tsdf();
  c.voxel_size_m = 0;
  EXPECT_THROW(c.Check(), Error);
}

TEST(MeshPly, RoundTripBinaryAndAsciiAndPclReadsIt) {
  const BoxRoom room;
  const auto kfs = Keyframes(room, 3);
  DenseMap map(Tsdf());
  for (size_t i = 0; i < kfs.size(); ++i) map.AddKeyframe(static_cast<int64_t>(i), kfs[i]);
  const TriangleMesh mesh = map.Mesh();
  ASSERT_GT(mesh.triangles.size(), 1000u);
  const std::string dir = testing::MakeTempDir();
  for (bool binary : {true, false}) {
    PlyWriteOptions options;
    options.binary = binary;
    const std::string path = dir + (binary ? "/b.ply" : "/a.ply");
    WritePly(path, mesh, options);
    const TriangleMesh back = ReadMeshPly(path);
    ASSERT_EQ(back.vertices.size(), mesh.vertices.size());
    ASSERT_EQ(back.colors.size(), mesh.colors.size());
    ASSERT_EQ(back.triangles.size(), mesh.triangles.size());
    for (size_t i = 0; i < mesh.vertices.size(); ++i) {
      ASSERT_LE((back.vertices[i] - mesh.vertices[i]).cwiseAbs().maxCoeff(), binary ? 0.f : 1e-6f);
      ASSERT_EQ(back.colors[i], mesh.colors[i]);
    }
    for (size_t i = 0; i < mesh.triangles.size(); ++i) ASSERT_EQ(back.triangles[i], mesh.triangles[i]);
    pcl::PolygonMesh pcl_mesh;
    ASSERT_EQ(pcl::io::loadPLYFile(path, pcl_mesh), 0);
    ASSERT_EQ(pcl_mesh.polygons.size(), mesh.triangles.size());
    EXPECT_EQ(pcl_mesh.polygons[7].vertices[2], static_cast<uint32_t>(mesh.triangles[7][2]));
    EXPECT_EQ(pcl_mesh.cloud.width * pcl_mesh.cloud.height, mesh.vertices.size());
  }
  // A point-cloud reader still reads the vertices of a mesh file.
  EXPECT_EQ(ReadPly(dir + "/b.ply").size(), mesh.vertices.size());
  // A face pointing past the vertices is an error naming the file.
  TriangleMesh bad = mesh;
  bad.triangles.push_back({0, 1, static_cast<int>(mesh.vertices.size())});
  EXPECT_THROW(WritePly(dir + "/bad.ply", bad), Error);
  EXPECT_FALSE(std::filesystem::exists(dir + "/bad.ply"));
}

}  // namespace
}  // namespace s2d
