// DenseMapper, the keyframe pipeline an embedding SLAM system calls: accuracy of
// the fused map on a scene with known geometry, re-fusion after UpdatePoses, the
// queue-full policies, worker errors, and concurrent callers (under
// ThreadSanitizer: tests/mapping/tsan_dense_mapper.sh, `SCOPE=tsan
// scripts/sanitize.sh`, or the ctest of -DS2D_TSAN_TESTS=ON).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <future>
#include <map>
#include <mutex>
#include <random>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/mapping/dense_mapper.h"
#include "test_scene.h"
#include "testing/testing.h"

namespace s2d {
namespace {

using testing::BoxRoom;
using testing::PoseAt;

// Expects `statement` to throw s2d::Error whose message contains `part`.
#define S2D_EXPECT_THROW_MSG(statement, part)                                        \
  do {                                                                               \
    try {                                                                            \
      statement;                                                                     \
      ADD_FAILURE() << #statement " did not throw";                                  \
    } catch (const Error& e) {                                                       \
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();    \
    }                                                                                \
  } while (0)

PinholeCamera Camera() { return PinholeCamera(130, 130, 79.5, 59.5, 160, 120); }

Eigen::Isometry3d TruePose(int i, int n) {
  const double s = static_cast<double>(i) / std::max(1, n - 1);
  return PoseAt({-0.5 + 1.0 * s, 0.1 * s, 0.2 * s}, -0.5 + 1.0 * s);
}

// A keyframe as a SLAM system would hand it over: the image, the pose and the
// world points of ~300 "landmarks" (true surface points at scattered pixels).
struct SceneKeyframe {
  KeyframeDepth truth;  // rendered depth + colour
  std::vector<Eigen::Vector3d> landmarks_in_world;
  cv::Mat sparse_depth;  // the same samples as a CV_32F image
};

// noise_m: Gaussian depth noise of each sample (a triangulated landmark's error).
SceneKeyframe MakeKeyframe(const BoxRoom& room, const Eigen::Isometry3d& pose, uint32_t seed,
                           double noise_m = 0) {
  SceneKeyframe k;
  k.truth = room.Render(Camera(), pose);
  k.sparse_depth = cv::Mat(k.truth.depth.size(), CV_32F, cv::Scalar(0));
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(0, k.truth.depth.cols - 1), v(0, k.truth.depth.rows - 1);
  std::normal_distribution<float> noise(0.f, static_cast<float>(noise_m));
  for (int i = 0; i < 300; ++i) {
    const int x = u(rng), y = v(rng);
    if (!(k.truth.depth.at<float>(y, x) > 0)) continue;
    const float z = k.truth.depth.at<float>(y, x) + (noise_m > 0 ? noise(rng) : 0.f);
    k.sparse_depth.at<float>(y, x) = z;
    k.landmarks_in_world.push_back(pose * Camera().Unproject(Eigen::Vector2d(x, y), z));
  }
  return k;
}

MapperKeyframe FromLandmarks(int64_t id, const SceneKeyframe& k, const Eigen::Isometry3d& pose) {
  MapperKeyframe m;
  m.id = id;
  m.rgb = k.truth.rgb;
  m.world_from_cam = pose;
  m.landmarks_in_world = k.landmarks_in_world;
  return m;
}

MapperKeyframe FromSparseDepth(int64_t id, const SceneKeyframe& k, const Eigen::Isometry3d& pose) {
  MapperKeyframe m;
  m.id = id;
  m.rgb = k.truth.rgb;
  m.world_from_cam = pose;
  m.sparse_depth = k.sparse_depth;
  return m;
}

DenseMapperOptions Delaunay() {
  DenseMapperOptions o;
  o.densify.backend = "delaunay";
  return o;
}

double DistanceQuantile(const BoxRoom& room, const PointCloud& cloud, double q) {
  std::vector<double> d;
  for (const auto& p : cloud.points) d.push_back(room.DistanceToSurface(p.cast<double>()));
  if (d.empty()) return 1e9;
  const size_t k = std::min(d.size() - 1, static_cast<size_t>(q * d.size()));
  std::nth_element(d.begin(), d.begin() + k, d.end());
  return d[k];
}
double MedianDistance(const BoxRoom& room, const PointCloud& cloud) {
  return DistanceQuantile(room, cloud, 0.5);
}

// A densifier that waits at a gate: keeps the worker busy so the queue fills.
struct GatedDensifier {
  std::shared_future<void> gate;
  std::shared_ptr<std::vector<int64_t>> seen = std::make_shared<std::vector<int64_t>>();
  std::shared_ptr<std::mutex> mutex = std::make_shared<std::mutex>();
  DensePrediction operator()(const MapperKeyframe& kf, const cv::Mat& sparse) const {
    gate.wait();
    {
      std::lock_guard<std::mutex> lock(*mutex);
      seen->push_back(kf.id);
    }
    DensePrediction p;
    p.depth = cv::Mat(sparse.size(), CV_32F, cv::Scalar(2.0f));
    p.trusted = cv::Mat(sparse.size(), CV_8U, cv::Scalar(255));
    return p;
  }
};

// Waits (bounded) until the worker has taken the first keyframe off the queue.
void WaitUntilQueued(const DenseMapper& mapper, size_t queued) {
  for (int i = 0; i < 500 && mapper.Stats().queued != queued; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ASSERT_EQ(mapper.Stats().queued, queued);
}

TEST(DenseMapper, FusedMapOfAKnownSceneIsAccurate) {
  const BoxRoom room;
  const int n = 8;
  DenseMapperOptions options = Delaunay();
  options.mapping.max_depth_step = 0.03;  // as `s2d densemap`: no flying pixels at silhouettes
  DenseMapper mapper(Camera(), options);
  for (int i = 0; i < n; ++i) {
    const SceneKeyframe k = MakeKeyframe(room, TruePose(i, n), 10 + i, /*noise_m=*/0.01);
    EXPECT_TRUE(mapper.AddKeyframe(FromLandmarks(i, k, TruePose(i, n))));
  }
  mapper.Flush();
  const DenseMapperStats stats = mapper.Stats();
  EXPECT_EQ(stats.submitted, 8u);
  EXPECT_EQ(stats.densified, 8u);
  EXPECT_EQ(stats.map_keyframes, 8u);
  EXPECT_EQ(stats.queued, 0u);
  const PointCloud map = mapper.Map();
  ASSERT_GT(map.size(), 20000u);
  // Landmarks with 1 cm depth noise, interpolated (Delaunay: linear in z, not
  // 1/z) and averaged per 2 cm voxel: measured median 4.7 mm, p90 2.7 cm.
  const double median = MedianDistance(room, map), p90 = DistanceQuantile(room, map, 0.9);
  std::printf("points fusion: %zu points, distance to the surface median %.4f m, p90 %.4f m\n",
              map.size(), median, p90);
  EXPECT_LT(median, 0.01);
  EXPECT_LT(p90, 0.04);

  const std::string path = testing::MakeTempDir() + "/map.ply";
  mapper.WritePly(path);
  EXPECT_EQ(ReadPly(path).size(), map.size());
  try {
    mapper.WriteMeshPly(path);  // points fusion without mapping.mesh has no mesh
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("mesh: true"), std::string::npos) << e.what();
  }
}

TEST(DenseMapper, TsdfFusionGivesAMesh) {
  const BoxRoom room;
  const int n = 8;
  DenseMapperOptions options = Delaunay();
  options.mapping.fusion = "tsdf";
  DenseMapper mapper(Camera(), options);
  for (int i = 0; i < n; ++i)
    mapper.AddKeyframe(FromLandmarks(i, MakeKeyframe(room, TruePose(i, n), 10 + i), TruePose(i, n)));
  mapper.Flush();
  const TriangleMesh mesh = mapper.Mesh();
  ASSERT_GT(mesh.triangles.size(), 1000u);
  PointCloud vertices;
  vertices.points = mesh.vertices;
  const double median = MedianDistance(room, vertices);
  std::printf("tsdf: %zu triangles, median vertex distance to the surface %.4f m\n",
              mesh.triangles.size(), median);
  EXPECT_LT(median, 0.01);
  const std::string path = testing::MakeTempDir() + "/mesh.ply";
  mapper.WriteMeshPly(path);
  EXPECT_EQ(ReadMeshPly(path).triangles.size(), mesh.triangles.size());
}

TEST(DenseMapper, PointsFusionWithMeshWritesBoth) {
  // What `s2d densemap` runs: the points map, and mesh.ply from a TSDF beside it.
  const BoxRoom room;
  const int n = 6;
  DenseMapperOptions options = Delaunay();
  options.mapping.mesh = true;
  DenseMapper mapper(Camera(), options), points_only(Camera(), Delaunay());
  for (int i = 0; i < n; ++i) {
    const SceneKeyframe kf = MakeKeyframe(room, TruePose(i, n), 20 + i);
    mapper.AddKeyframe(FromLandmarks(i, kf, TruePose(i, n)));
    points_only.AddKeyframe(FromLandmarks(i, kf, TruePose(i, n)));
  }
  mapper.Flush();
  points_only.Flush();
  const MapSnapshot snapshot = mapper.Snapshot();
  ASSERT_GT(snapshot.mesh.triangles.size(), 1000u);
  EXPECT_EQ(snapshot.cloud.size(), points_only.Map().size());  // the points map, not the vertices
  PointCloud vertices;
  vertices.points = snapshot.mesh.vertices;
  EXPECT_LT(MedianDistance(room, vertices), 0.01);
  const MapFiles files = mapper.Save(testing::MakeTempDir());
  EXPECT_EQ(ReadPly(files.map_ply).size(), snapshot.cloud.size());
  EXPECT_EQ(ReadMeshPly(files.mesh_ply).triangles.size(), snapshot.mesh.triangles.size());
  EXPECT_EQ(cv::imread(files.views_png).rows, 2 * MapViewOptions{}.height);
}

TEST(DenseMapper, SaveWritesTheMapMeshAndViewsAsOneUnit) {
  const BoxRoom room;
  const int n = 6;
  DenseMapperOptions options = Delaunay();
  options.mapping.fusion = "tsdf";
  const std::string dir = testing::MakeTempDir();
  {
    DenseMapper mapper(Camera(), options);
    for (int i = 0; i < n; ++i)
      mapper.AddKeyframe(FromLandmarks(i, MakeKeyframe(room, TruePose(i, n), 20 + i), TruePose(i, n)));
    mapper.Flush();
    const MapSnapshot snapshot = mapper.Snapshot();
    EXPECT_EQ(snapshot.world_from_cam.size(), static_cast<size_t>(n));
    const MapFiles files = mapper.Save(dir);
    EXPECT_EQ(ReadPly(files.map_ply).size(), snapshot.cloud.size());
    EXPECT_EQ(ReadMeshPly(files.mesh_ply).triangles.size(), snapshot.mesh.triangles.size());
    // map_views.png: the points and, below them, the mesh.
    const cv::Mat views = cv::imread(files.views_png);
    EXPECT_EQ(views.rows, 2 * MapViewOptions{}.height);
  }
  // A points-fusion save into the same folder: the earlier mesh.ply is not
  // left beside the new map.
  DenseMapper points(Camera(), Delaunay());
  for (int i = 0; i < n; ++i)
    points.AddKeyframe(FromLandmarks(i, MakeKeyframe(room, TruePose(i, n), 20 + i), TruePose(i, n)));
  points.Flush();
  const MapFiles files = points.Save(dir);
  EXPECT_TRUE(files.mesh_ply.empty());
  EXPECT_FALSE(FileExists(dir + "/mesh.ply"));
  EXPECT_EQ(ListDirectory(dir), (std::vector<std::string>{"manifest.txt", "map.ply", "map_views.png"}));
  EXPECT_EQ(cv::imread(files.views_png).rows, MapViewOptions{}.height);  // no mesh row
  // An empty map writes nothing and leaves the folder as it was.
  DenseMapper empty(Camera(), Delaunay());
  S2D_EXPECT_THROW_MSG(empty.Save(dir), "the map is empty");
  EXPECT_EQ(ListDirectory(dir), (std::vector<std::string>{"manifest.txt", "map.ply", "map_views.png"}));
}

TEST(DenseMapper, UpdatePosesReFusesTheMap) {
  const BoxRoom room;
  const int n = 6;
  std::vector<SceneKeyframe> kfs;
  for (int i = 0; i < n; ++i) kfs.push_back(MakeKeyframe(room, TruePose(i, n), 20 + i));
  // Drifted poses (what the tracker had before bundle adjustment); the sparse
  // depth is per camera, so only the stitching is off.
  const auto drifted = [&](int i) {
    Eigen::Isometry3d p = TruePose(i, n);
    p.translation() += Eigen::Vector3d(0.05 * i, -0.03 * i, 0.04 * i);
    return p;
  };
  DenseMapper reference(Camera(), Delaunay());
  DenseMapper mapper(Camera(), Delaunay());
  for (int i = 0; i < n; ++i) {
    reference.AddKeyframe(FromSparseDepth(i, kfs[i], TruePose(i, n)));
    mapper.AddKeyframe(FromSparseDepth(i, kfs[i], drifted(i)));
  }
  reference.Flush();
  mapper.Flush();
  const double before = MedianDistance(room, mapper.Map());
  std::map<int64_t, Eigen::Isometry3d> refined;
  for (int i = 0; i < n; ++i) refined[i] = TruePose(i, n);
  mapper.UpdatePoses(refined);
  const PointCloud after_map = mapper.Map();
  const double after = MedianDistance(room, after_map);
  std::printf("median distance to the surface: drifted poses %.4f m, after UpdatePoses %.4f m\n",
              before, after);
  EXPECT_GT(before, 0.03);
  EXPECT_LT(after, 0.01);
  EXPECT_NEAR(after, MedianDistance(room, reference.Map()), 1e-4);
  EXPECT_EQ(after_map.size(), reference.Map().size());
  EXPECT_EQ(mapper.Stats().pose_updates, 1u);
}

TEST(DenseMapper, UpdatePosesReachesKeyframesStillQueued) {
  std::promise<void> open;
  GatedDensifier densifier{open.get_future().share()};
  DenseMapperOptions options;
  DenseMapper mapper(Camera(), options, densifier);
  const BoxRoom room;
  const SceneKeyframe k = MakeKeyframe(room, TruePose(0, 2), 1);
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(100, 0, 0);
  mapper.AddKeyframe(FromSparseDepth(0, k, far));  // taken by the worker, waits at the gate
  WaitUntilQueued(mapper, 0);
  mapper.AddKeyframe(FromSparseDepth(1, k, far));  // queued
  mapper.UpdatePoses({{0, Eigen::Isometry3d::Identity()}, {1, Eigen::Isometry3d::Identity()}});
  open.set_value();
  mapper.Flush();
  const PointCloud map = mapper.Map();
  ASSERT_FALSE(map.empty());
  for (const auto& p : map.points) ASSERT_LT(std::abs(p.x()), 10.f) << "a keyframe kept its stale pose";
}

TEST(DenseMapper, RejectPolicyRefusesKeyframesWhenTheQueueIsFull) {
  std::promise<void> open;
  GatedDensifier densifier{open.get_future().share()};
  DenseMapperOptions options;
  options.queue_capacity = 2;
  options.when_full = "reject";
  DenseMapper mapper(Camera(), options, densifier);
  const SceneKeyframe k = MakeKeyframe(BoxRoom{}, TruePose(0, 2), 1);
  EXPECT_TRUE(mapper.AddKeyframe(FromSparseDepth(0, k, TruePose(0, 2))));
  WaitUntilQueued(mapper, 0);
  EXPECT_TRUE(mapper.AddKeyframe(FromSparseDepth(1, k, TruePose(0, 2))));
  EXPECT_TRUE(mapper.AddKeyframe(FromSparseDepth(2, k, TruePose(0, 2))));
  EXPECT_FALSE(mapper.AddKeyframe(FromSparseDepth(3, k, TruePose(0, 2))));
  EXPECT_EQ(mapper.Stats().rejected, 1u);
  EXPECT_EQ(mapper.Stats().max_queued, 2u);
  open.set_value();
  mapper.Flush();
  EXPECT_EQ(*densifier.seen, (std::vector<int64_t>{0, 1, 2}));
  EXPECT_EQ(mapper.Stats().densified, 3u);
}

TEST(DenseMapper, DropOldestPolicyDiscardsTheOldestWaitingKeyframe) {
  std::promise<void> open;
  GatedDensifier densifier{open.get_future().share()};
  DenseMapperOptions options;
  options.queue_capacity = 2;
  options.when_full = "drop_oldest";
  DenseMapper mapper(Camera(), options, densifier);
  const SceneKeyframe k = MakeKeyframe(BoxRoom{}, TruePose(0, 2), 1);
  EXPECT_TRUE(mapper.AddKeyframe(FromSparseDepth(0, k, TruePose(0, 2))));
  WaitUntilQueued(mapper, 0);
  for (int id = 1; id <= 4; ++id) EXPECT_TRUE(mapper.AddKeyframe(FromSparseDepth(id, k, TruePose(0, 2))));
  EXPECT_EQ(mapper.Stats().dropped, 2u);
  open.set_value();
  mapper.Flush();
  EXPECT_EQ(*densifier.seen, (std::vector<int64_t>{0, 3, 4}));
  EXPECT_EQ(mapper.Stats().map_keyframes, 3u);
}

TEST(DenseMapper, BlockPolicyMakesTheCallerWaitAndLosesNothing) {
  std::promise<void> open;
  GatedDensifier densifier{open.get_future().share()};
  DenseMapperOptions options;
  options.queue_capacity = 1;
  DenseMapper mapper(Camera(), options, densifier);
  const SceneKeyframe k = MakeKeyframe(BoxRoom{}, TruePose(0, 2), 1);
  mapper.AddKeyframe(FromSparseDepth(0, k, TruePose(0, 2)));
  WaitUntilQueued(mapper, 0);
  mapper.AddKeyframe(FromSparseDepth(1, k, TruePose(0, 2)));
  std::atomic<bool> returned{false};
  std::thread producer([&] {
    mapper.AddKeyframe(FromSparseDepth(2, k, TruePose(0, 2)));
    returned = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_FALSE(returned.load()) << "AddKeyframe returned although the queue was full";
  open.set_value();
  producer.join();
  EXPECT_TRUE(returned.load());
  mapper.Flush();
  EXPECT_EQ(*densifier.seen, (std::vector<int64_t>{0, 1, 2}));
  EXPECT_GT(mapper.Stats().blocked_ms, 50.0);
  EXPECT_EQ(mapper.Stats().dropped + mapper.Stats().rejected, 0u);
}

TEST(DenseMapper, ConcurrentCallersAllGetTheirKeyframesFused) {
  const BoxRoom room;
  const int threads = 4, per_thread = 4, n = threads * per_thread;
  std::vector<SceneKeyframe> kfs;
  for (int i = 0; i < n; ++i) kfs.push_back(MakeKeyframe(room, TruePose(i, n), 40 + i));
  DenseMapperOptions options = Delaunay();
  options.queue_capacity = 3;
  DenseMapper mapper(Camera(), options);
  std::atomic<bool> done{false};
  // A reader that snapshots the map, the statistics and moves poses meanwhile.
  size_t snapshots = 0;
  std::thread reader([&] {
    while (!done) {
      (void)mapper.Map();
      (void)mapper.Stats();
      const MapSnapshot s = mapper.Snapshot();
      // One moment: every pose in the snapshot belongs to a fused keyframe.
      EXPECT_LE(s.world_from_cam.size(), static_cast<size_t>(n));
      mapper.UpdatePoses({{0, TruePose(0, n)}});
      ++snapshots;
    }
  });
  std::vector<std::thread> producers;
  for (int t = 0; t < threads; ++t) {
    producers.emplace_back([&, t] {
      for (int j = 0; j < per_thread; ++j) {
        const int i = t * per_thread + j;
        mapper.AddKeyframe(FromLandmarks(i, kfs[i], TruePose(i, n)));
      }
    });
  }
  for (auto& p : producers) p.join();
  mapper.Flush();
  done = true;
  reader.join();
  const DenseMapperStats stats = mapper.Stats();
  EXPECT_EQ(stats.submitted, static_cast<size_t>(n));
  EXPECT_EQ(stats.densified, static_cast<size_t>(n));
  EXPECT_EQ(stats.map_keyframes, static_cast<size_t>(n));
  EXPECT_LE(stats.max_queued, 3u);
  EXPECT_GT(snapshots, 0u);
  EXPECT_EQ(mapper.Snapshot().world_from_cam.size(), static_cast<size_t>(n));
  EXPECT_LT(MedianDistance(room, mapper.Map()), 0.01);
}

TEST(DenseMapper, AWorkerErrorReachesTheCaller) {
  const auto failing = [](const MapperKeyframe& kf, const cv::Mat& sparse) -> DensePrediction {
    if (kf.id == 1) throw Error("densifier failed on keyframe 1");
    DensePrediction p;
    p.depth = cv::Mat(sparse.size(), CV_32F, cv::Scalar(2.0f));
    p.trusted = cv::Mat(sparse.size(), CV_8U, cv::Scalar(255));
    return p;
  };
  DenseMapper mapper(Camera(), DenseMapperOptions{}, failing);
  const SceneKeyframe k = MakeKeyframe(BoxRoom{}, TruePose(0, 2), 1);
  mapper.AddKeyframe(FromSparseDepth(0, k, TruePose(0, 2)));
  mapper.AddKeyframe(FromSparseDepth(1, k, TruePose(0, 2)));
  S2D_EXPECT_THROW_MSG(mapper.Flush(), "densifier failed on keyframe 1");
  EXPECT_THROW(mapper.AddKeyframe(FromSparseDepth(2, k, TruePose(0, 2))), Error);
  EXPECT_EQ(mapper.Stats().densified, 1u);
}

TEST(DenseMapper, KeyframesWithTooFewSamplesAreSkipped) {
  DenseMapper mapper(Camera(), Delaunay());
  MapperKeyframe kf;
  kf.id = 7;
  kf.rgb = cv::Mat(120, 160, CV_8UC3, cv::Scalar(0, 0, 0));
  kf.sparse_depth = cv::Mat(120, 160, CV_32F, cv::Scalar(0));
  kf.sparse_depth.at<float>(10, 10) = 2;
  kf.sparse_depth.at<float>(20, 30) = 50;  // beyond mapping.max_depth_m
  mapper.AddKeyframe(kf);
  mapper.Flush();
  EXPECT_EQ(mapper.Stats().skipped_few_samples, 1u);
  EXPECT_EQ(mapper.Stats().far_samples_dropped, 1u);
  EXPECT_TRUE(mapper.Map().empty());
}

TEST(DenseMapper, BadOptionsAndModelsFailBeforeAnyKeyframe) {
  DenseMapperOptions options = Delaunay();
  options.queue_capacity = 0;
  S2D_EXPECT_THROW_MSG(DenseMapper(Camera(), options), "queue_capacity");
  options = Delaunay();
  options.when_full = "wait";
  S2D_EXPECT_THROW_MSG(DenseMapper(Camera(), options), "when_full");
  options = DenseMapperOptions{};
  options.densify.backend = "cnn";
  options.densify.model_path = "/nonexistent/model.s2dm";
  S2D_EXPECT_THROW_MSG(DenseMapper(Camera(), options), "/nonexistent/model.s2dm");
}

}  // namespace
}  // namespace s2d
