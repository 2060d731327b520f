#include "s2d/core/synthetic.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>

#include "s2d/core/dataset.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/image_io.h"
#include "testing/testing.h"
// White-box: the shadow light buffers are checked against brute force.
#include "../../core/src/synthetic_internal.h"

namespace s2d {
namespace {

SynthConfig SmallConfig() {
  SynthConfig config;
  config.width = 160;
  config.height = 120;
  config.num_frames = 60;
  return config;
}

TEST(SynthConfig, DefaultsAreValidAndBadFieldsAreNamed) {
  SynthConfig config;
  EXPECT_NO_THROW(config.Check());
  config.fps = 0;
  try {
    config.Check();
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("synth.fps"), std::string::npos) << e.what();
  }
  config = SynthConfig();
  config.room_size_min_m = 1.0;  // no space for the camera path with 0.5 m clearance
  EXPECT_THROW(config.Check(), Error);
  // The camera is NYU's colour camera rescaled.
  const PinholeCamera cam = SmallConfig().Camera();
  EXPECT_EQ(cam.width(), 160);
  EXPECT_NEAR(cam.fx(), PinholeCamera::NyuColor().fx() / 4, 1e-9);
  EXPECT_FALSE(cam.HasDistortion());
}

TEST(SyntheticScene, BareRoomRayDistancesAreExact) {
  SynthConfig config = SmallConfig();
  config.num_objects = 0;
  config.num_pictures = 0;
  const SyntheticScene scene = SyntheticScene::Generate(config, 7);
  EXPECT_EQ(scene.NumPrimitives(), 0);
  const Eigen::Vector3d room = scene.RoomSize();
  EXPECT_GE(room.x(), config.room_size_min_m);
  EXPECT_LE(room.x(), config.room_size_max_m);
  EXPECT_GE(room.z(), config.room_height_min_m);
  EXPECT_LE(room.z(), config.room_height_max_m);
  const Eigen::Vector3d p(0.3 * room.x(), 0.6 * room.y(), 0.45 * room.z());
  EXPECT_NEAR(*scene.CastRay(p, Eigen::Vector3d(1, 0, 0)), room.x() - p.x(), 1e-9);
  EXPECT_NEAR(*scene.CastRay(p, Eigen::Vector3d(-1, 0, 0)), p.x(), 1e-9);
  EXPECT_NEAR(*scene.CastRay(p, Eigen::Vector3d(0, 2, 0)), room.y() - p.y(), 1e-9);
  EXPECT_NEAR(*scene.CastRay(p, Eigen::Vector3d(0, 0, -1)), p.z(), 1e-9);
  // A diagonal ray to the floor.
  const Eigen::Vector3d d = Eigen::Vector3d(0.1, 0.2, -1).normalized();
  EXPECT_NEAR(*scene.CastRay(p, d), p.z() / -d.z(), 1e-9);
  // Outside the room, looking away from it: nothing.
  EXPECT_FALSE(scene.CastRay(Eigen::Vector3d(-1, 1, 1), Eigen::Vector3d(-1, 0, 0)).has_value());
  EXPECT_NEAR(scene.DistanceToSurfaces(p),
              std::min({p.x(), p.z(), room.x() - p.x(), p.y(), room.y() - p.y(), room.z() - p.z()}),
              1e-12);
}

TEST(SyntheticScene, RenderedDepthAgreesWithCastRay) {
  const SynthConfig config = SmallConfig();
  for (int seed : {1, 2}) {
    const SyntheticScene scene = SyntheticScene::Generate(config, seed);
    EXPECT_GT(scene.NumPrimitives(), 5) << "seed " << seed;
    const Trajectory trajectory = scene.MakeTrajectory(config);
    const PinholeCamera cam = config.Camera();
    for (size_t f : {size_t{0}, trajectory.size() / 2}) {
      const Eigen::Isometry3d& world_from_cam = trajectory[f].world_from_cam;
      const RgbdFrame frame = scene.Render(cam, world_from_cam);
      ASSERT_EQ(frame.rgb.type(), CV_8UC3);
      ASSERT_EQ(frame.depth.type(), CV_32F);
      ASSERT_EQ(frame.depth.cols, 160);
      ASSERT_TRUE(frame.world_from_cam.has_value());
      EXPECT_TRUE(frame.world_from_cam->isApprox(world_from_cam));
      int checked = 0;
      for (int y = 1; y < cam.height(); y += 7) {
        for (int x = 2; x < cam.width(); x += 9) {
          const Eigen::Vector3d ray_in_cam = cam.Unproject(Eigen::Vector2d(x, y), 1.0);
          const auto distance = scene.CastRay(world_from_cam.translation(),
                                              world_from_cam.linear() * ray_in_cam.normalized());
          ASSERT_TRUE(distance.has_value());
          // Ray distance -> z-depth.
          const double z = *distance / ray_in_cam.norm();
          EXPECT_NEAR(frame.depth.at<float>(y, x), z, 1e-5 * z)
              << "seed " << seed << " px " << x << "," << y;
          ++checked;
        }
      }
      EXPECT_GT(checked, 200);
    }
  }
}

TEST(SyntheticScene, RendersThroughADistortedCamera) {
  const SynthConfig config = SmallConfig();
  const SyntheticScene scene = SyntheticScene::Generate(config, 2);
  const Eigen::Isometry3d world_from_cam = scene.MakeTrajectory(config)[5].world_from_cam;
  const PinholeCamera distorted = PinholeCamera::NyuColor().Resized(160, 120);
  ASSERT_TRUE(distorted.HasDistortion());
  const RgbdFrame frame = scene.Render(distorted, world_from_cam);
  const RgbdFrame pinhole = scene.Render(distorted.WithoutDistortion(), world_from_cam);
  EXPECT_GT(cv::norm(frame.depth, pinhole.depth, cv::NORM_L1), 0);
  for (int y = 0; y < 120; y += 11) {
    for (int x = 0; x < 160; x += 13) {
      const Eigen::Vector3d ray = distorted.Unproject(Eigen::Vector2d(x, y), 1.0);
      const double z =
          *scene.CastRay(world_from_cam.translation(), world_from_cam.linear() * ray.normalized()) /
          ray.norm();
      EXPECT_NEAR(frame.depth.at<float>(y, x), z, 1e-5 * z);
    }
  }
}

// Inverse depth is affine in the pixel coordinates on a plane, so bilinear
// interpolation of 1/z is exact on the planar surfaces that dominate the scene.
std::optional<double> InterpolateDepth(const cv::Mat& depth, const Eigen::Vector2d& px) {
  const int x0 = static_cast<int>(std::floor(px.x())), y0 = static_cast<int>(std::floor(px.y()));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= depth.cols || y0 + 1 >= depth.rows) return std::nullopt;
  const double ax = px.x() - x0, ay = px.y() - y0;
  double inv[4];
  for (int k = 0; k < 4; ++k) {
    const float z = depth.at<float>(y0 + k / 2, x0 + k % 2);
    if (z <= 0) return std::nullopt;
    inv[k] = 1.0 / z;
  }
  const double i =
      (1 - ay) * ((1 - ax) * inv[0] + ax * inv[1]) + ay * ((1 - ax) * inv[2] + ax * inv[3]);
  return 1.0 / i;
}

TEST(SyntheticScene, MultiViewDepthIsConsistentUnderGroundTruthPoses) {
  SynthConfig config = SmallConfig();
  config.width = 320;
  config.height = 240;
  const SyntheticScene scene = SyntheticScene::Generate(config, 3);
  const Trajectory trajectory = scene.MakeTrajectory(config);
  const PinholeCamera cam = config.Camera();
  for (const auto& [i, j] : {std::pair<int, int>{0, 6}, {20, 35}}) {
    const RgbdFrame a = scene.Render(cam, trajectory[i].world_from_cam);
    const RgbdFrame b = scene.Render(cam, trajectory[j].world_from_cam);
    const Eigen::Isometry3d b_from_a =
        trajectory[j].world_from_cam.inverse() * trajectory[i].world_from_cam;
    // The poses really differ (else the test proves nothing).
    EXPECT_GT(b_from_a.translation().norm(), 0.03);
    int visible = 0, consistent = 0, colour_close = 0;
    for (int y = 0; y < cam.height(); y += 2) {
      for (int x = 0; x < cam.width(); x += 2) {
        const float z = a.depth.at<float>(y, x);
        ASSERT_GT(z, 0);
        const Eigen::Vector3d point_in_b = b_from_a * cam.Unproject(Eigen::Vector2d(x, y), z);
        Eigen::Vector2d px;
        if (!cam.Project(point_in_b, &px)) continue;
        const auto zb = InterpolateDepth(b.depth, px);
        if (!zb) continue;
        ++visible;
        if (std::abs(*zb - point_in_b.z()) < 0.01) {
          ++consistent;
          // Lambertian shading and surface-attached textures: the colour is the
          // same from both views (up to resampling).
          const cv::Vec3b ca = a.rgb.at<cv::Vec3b>(y, x);
          const cv::Vec3b cb = b.rgb.at<cv::Vec3b>(static_cast<int>(std::lround(px.y())),
                                                   static_cast<int>(std::lround(px.x())));
          int diff = 0;
          for (int c = 0; c < 3; ++c) diff = std::max(diff, std::abs(ca[c] - cb[c]));
          if (diff <= 30) ++colour_close;
        }
      }
    }
    EXPECT_GT(visible, cam.width() * cam.height() / 4 / 2);
    EXPECT_GT(consistent, 0.95 * visible) << i << "->" << j << ": " << consistent << "/" << visible;
    EXPECT_GT(colour_close, 0.8 * consistent) << colour_close << "/" << consistent;
  }
}

TEST(SyntheticScene, DeterministicPerSeedAndThreadCount) {
  const SynthConfig config = SmallConfig();
  const SyntheticScene a = SyntheticScene::Generate(config, 11);
  const SyntheticScene b = SyntheticScene::Generate(config, 11);
  const SyntheticScene c = SyntheticScene::Generate(config, 12);
  const Trajectory ta = a.MakeTrajectory(config), tb = b.MakeTrajectory(config);
  ASSERT_EQ(ta.size(), tb.size());
  for (size_t i = 0; i < ta.size(); ++i) {
    EXPECT_TRUE(ta[i].world_from_cam.isApprox(tb[i].world_from_cam, 0));
  }
  const PinholeCamera cam = config.Camera();
  const RgbdFrame fa = a.Render(cam, ta[10].world_from_cam, 1);
  const RgbdFrame fb = b.Render(cam, ta[10].world_from_cam, 3);
  EXPECT_EQ(cv::norm(fa.rgb, fb.rgb, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(fa.depth, fb.depth, cv::NORM_INF), 0);
  const RgbdFrame fc = c.Render(cam, c.MakeTrajectory(config)[10].world_from_cam);
  EXPECT_GT(cv::norm(fa.rgb, fc.rgb, cv::NORM_L1) / fa.rgb.total(), 10.0);
  EXPECT_GT(cv::norm(fa.depth, fc.depth, cv::NORM_L1) / fa.depth.total(), 0.1);
  EXPECT_NE(a.RoomSize().x(), c.RoomSize().x());
}

// A seed names one scene on every compiler. The values are those of the GCC
// build that made every published number and training set; a draw whose order
// the compiler picks (two draws as arguments of one call) gives Clang another
// room, and fails here in the sanitizer build.
TEST(SyntheticScene, SeedGivesTheSameSceneOnEveryCompiler) {
  SynthConfig config;
  config.width = 64;
  config.height = 48;
  const SyntheticScene scene = SyntheticScene::Generate(config, 3);
  const Trajectory t = scene.MakeTrajectory(config);
  const Eigen::Vector3d room = scene.RoomSize();
  const Eigen::Vector3d start = t.front().world_from_cam.translation();
  const RgbdFrame frame = scene.Render(config.Camera(), t[20].world_from_cam, 1);
  const double rgb_mean = cv::mean(frame.rgb.reshape(1))[0], depth_mean = cv::mean(frame.depth)[0];
  std::printf("room %.6f %.6f %.6f start %.6f %.6f %.6f rgb mean %.6f depth mean %.6f\n", room.x(),
              room.y(), room.z(), start.x(), start.y(), start.z(), rgb_mean, depth_mean);
  EXPECT_NEAR(room.x(), 7.706664, 1e-5);
  EXPECT_NEAR(room.y(), 3.393509, 1e-5);
  EXPECT_NEAR(room.z(), 2.615004, 1e-5);
  EXPECT_NEAR(start.x(), 1.680249, 1e-5);
  EXPECT_NEAR(start.y(), 2.281666, 1e-5);
  EXPECT_NEAR(start.z(), 1.126537, 1e-5);
  // The render depends on every material and object draw; rounding may differ
  // by compiler, another scene by far more.
  EXPECT_NEAR(rgb_mean, 120.753906, 0.05);
  EXPECT_NEAR(depth_mean, 3.489157, 1e-3);
}

TEST(SyntheticScene, DepthRangeIsNyuLikeAndImagesAreTextured) {
  const SynthConfig config = SmallConfig();
  double lo = 1e9, hi = 0;
  for (int seed = 1; seed <= 4; ++seed) {
    const SyntheticScene scene = SyntheticScene::Generate(config, seed);
    const Trajectory trajectory = scene.MakeTrajectory(config);
    for (size_t f = 0; f < trajectory.size(); f += 20) {
      const RgbdFrame frame = scene.Render(config.Camera(), trajectory[f].world_from_cam);
      int valid = 0;
      for (int y = 0; y < frame.depth.rows; ++y) {
        for (int x = 0; x < frame.depth.cols; ++x) {
          const float z = frame.depth.at<float>(y, x);
          if (z <= 0) continue;
          ++valid;
          lo = std::min<double>(lo, z);
          hi = std::max<double>(hi, z);
        }
      }
      // A closed room: every pixel sees a surface.
      EXPECT_EQ(valid, frame.depth.rows * frame.depth.cols);
      // Texture: the grey image is far from flat.
      cv::Mat grey, mean, stddev;
      cv::Mat(frame.rgb.reshape(1)).convertTo(grey, CV_64F);
      cv::meanStdDev(grey, mean, stddev);
      EXPECT_GT(stddev.at<double>(0), 15) << "seed " << seed << " frame " << f;
      EXPECT_GT(mean.at<double>(0), 40) << "too dark, seed " << seed;
      EXPECT_LT(mean.at<double>(0), 220) << "too bright, seed " << seed;
    }
  }
  EXPECT_GE(lo, 0.3);
  EXPECT_LE(hi, 12.0);
  EXPECT_LT(lo, 2.0);
  EXPECT_GT(hi, 3.0);
}

// Plain walls keep the room (depth, path) and take the corners off the walls
// and the ceiling, not off the floor or the furniture.
TEST(SyntheticScene, PlainWallsAreTexturelessInTheSameRoom) {
  SynthConfig textured = SmallConfig();
  textured.width = 320;
  textured.height = 240;
  SynthConfig plain = textured;
  plain.plain_wall_chance = 1;
  EXPECT_NO_THROW(plain.Check());
  // The same room without furniture: room size, materials and path are drawn
  // before any object, so where its depth equals the full room's the pixel
  // sees the room's own surfaces.
  SynthConfig bare = textured;
  bare.num_objects = 0;
  bare.num_pictures = 0;
  const PinholeCamera camera = textured.Camera();
  // FAST at ORB's default threshold: the corners the VO and the orb sampler start from.
  auto corners = [](const cv::Mat& rgb, const cv::Mat& mask, bool inside) {
    cv::Mat grey;
    cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
    std::vector<cv::KeyPoint> keypoints;
    cv::FAST(grey, keypoints, 20);
    int n = 0;
    for (const auto& k : keypoints) n += (mask.at<uint8_t>(k.pt) != 0) == inside;
    return n;
  };
  int walls_textured = 0, walls_plain = 0, rest_textured = 0, rest_plain = 0;
  for (int seed = 1; seed <= 4; ++seed) {
    const SyntheticScene a = SyntheticScene::Generate(textured, seed);
    const SyntheticScene b = SyntheticScene::Generate(plain, seed);
    const SyntheticScene room = SyntheticScene::Generate(bare, seed);
    const Trajectory ta = a.MakeTrajectory(textured), tb = b.MakeTrajectory(plain);
    ASSERT_EQ(ta.size(), tb.size());
    for (size_t f = 0; f < ta.size(); f += 30) {
      const Eigen::Isometry3d& pose = ta[f].world_from_cam;
      EXPECT_TRUE(pose.isApprox(tb[f].world_from_cam, 1e-12));
      const RgbdFrame fa = a.Render(camera, pose);
      const RgbdFrame fb = b.Render(camera, pose);
      EXPECT_EQ(cv::norm(fa.depth, fb.depth, cv::NORM_INF), 0) << "seed " << seed;
      const RgbdFrame fr = room.Render(camera, pose);
      cv::Mat walls(fa.depth.size(), CV_8U, cv::Scalar(0));
      for (int y = 0; y < walls.rows; ++y) {
        for (int x = 0; x < walls.cols; ++x) {
          const float z = fa.depth.at<float>(y, x);
          const Eigen::Vector3d p = pose * camera.Unproject({x, y}, z);
          if (std::abs(z - fr.depth.at<float>(y, x)) < 1e-4f && p.z() > 0.02)
            walls.at<uint8_t>(y, x) = 255;
        }
      }
      cv::erode(walls, walls, cv::Mat(), {-1, -1}, 4);  // off the edges with the furniture
      walls_textured += corners(fa.rgb, walls, true);
      walls_plain += corners(fb.rgb, walls, true);
      rest_textured += corners(fa.rgb, walls, false);
      rest_plain += corners(fb.rgb, walls, false);
    }
  }
  std::printf("FAST corners on walls and ceiling: textured %d, plain %d; elsewhere %d, %d\n",
              walls_textured, walls_plain, rest_textured, rest_plain);
  EXPECT_LT(walls_plain, 0.1 * walls_textured);
  EXPECT_GT(walls_textured, 100);
  EXPECT_NEAR(rest_plain, rest_textured, 0.15 * rest_textured);

  plain.plain_wall_chance = 1.5;
  EXPECT_THROW(plain.Check(), Error);
}

TEST(SyntheticScene, TrajectoryIsSmoothAndKeepsClearance) {
  SynthConfig config;
  config.num_frames = 300;
  SynthConfig small_room = config;  // the tightest room the config allows
  small_room.room_size_max_m = small_room.room_size_min_m;
  small_room.position_jitter_m = 0.08;
  for (int seed = 1; seed <= 16; ++seed) {
    if (seed == 13) config = small_room;
    const SyntheticScene scene = SyntheticScene::Generate(config, seed);
    const Trajectory t = scene.MakeTrajectory(config);
    ASSERT_EQ(t.size(), 300u);
    const double dt = 1 / config.fps;
    EXPECT_NEAR(t[1].timestamp - t[0].timestamp, dt, 1e-12);
    double path_length = 0;
    for (size_t i = 0; i < t.size(); ++i) {
      const Eigen::Vector3d p = t[i].world_from_cam.translation();
      EXPECT_GE(scene.DistanceToSurfaces(p), config.min_clearance_m)
          << "seed " << seed << " frame " << i << " at " << p.transpose();
      // Proper rotation.
      EXPECT_NEAR(t[i].world_from_cam.linear().determinant(), 1, 1e-9);
      if (i == 0) continue;
      const Eigen::Vector3d v = (p - t[i - 1].world_from_cam.translation()) / dt;
      path_length += v.norm() * dt;
      EXPECT_LT(v.norm(), 1.5) << "seed " << seed << " frame " << i;
      const double angle = Eigen::AngleAxisd(t[i - 1].world_from_cam.linear().transpose() *
                                             t[i].world_from_cam.linear())
                               .angle();
      EXPECT_LT(angle / dt, 1.0) << "rad/s, seed " << seed << " frame " << i;
      if (i + 1 < t.size()) {
        const Eigen::Vector3d a = (t[i + 1].world_from_cam.translation() - 2 * p +
                                   t[i - 1].world_from_cam.translation()) /
                                  (dt * dt);
        EXPECT_LT(a.norm(), 4.0) << "m/s^2, seed " << seed << " frame " << i;
      }
    }
    // It moves (roughly at the configured speed).
    EXPECT_GT(path_length, 0.4 * config.camera_speed_mps * t.back().timestamp);
    EXPECT_LT(path_length, 2.5 * config.camera_speed_mps * t.back().timestamp);
  }
}

TEST(SyntheticScene, SensorEffectsChangeTheFrameDeterministically) {
  SynthConfig config = SmallConfig();
  const SyntheticScene scene = SyntheticScene::Generate(config, 5);
  const RgbdFrame clean =
      scene.Render(config.Camera(), scene.MakeTrajectory(config)[0].world_from_cam);
  config.EnableSensorEffects();
  RgbdFrame noisy = clean, noisy2 = clean;
  noisy.rgb = clean.rgb.clone();
  noisy.depth = clean.depth.clone();
  noisy2.rgb = clean.rgb.clone();
  noisy2.depth = clean.depth.clone();
  ApplySensorEffects(config, 42, &noisy);
  ApplySensorEffects(config, 42, &noisy2);
  EXPECT_EQ(cv::norm(noisy.rgb, noisy2.rgb, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(noisy.depth, noisy2.depth, cv::NORM_INF), 0);
  EXPECT_GT(cv::norm(noisy.rgb, clean.rgb, cv::NORM_L1), 0);
  int holes = 0, valid = 0;
  double sum_sq = 0, expected_sq = 0;
  for (int y = 0; y < clean.depth.rows; ++y) {
    for (int x = 0; x < clean.depth.cols; ++x) {
      const float z = clean.depth.at<float>(y, x), zn = noisy.depth.at<float>(y, x);
      if (zn == 0) {
        ++holes;
        continue;
      }
      ++valid;
      sum_sq += (zn - z) * (zn - z);
      const double sigma = config.depth_noise_std_m * z * z;
      expected_sq += sigma * sigma;
    }
  }
  EXPECT_GT(holes, 0);
  EXPECT_LT(holes, 0.2 * clean.depth.total());
  // Noise std follows std_at_1m * z^2.
  EXPECT_NEAR(std::sqrt(sum_sq / valid), std::sqrt(expected_sq / valid),
              0.1 * std::sqrt(expected_sq / valid));
}

TEST(WriteSyntheticSequence, WritesTumLayoutThatRoundTrips) {
  SynthConfig config;
  config.width = 80;
  config.height = 60;
  config.num_frames = 6;
  config.seed = 4;
  const std::string dir = testing::MakeTempDir();
  const SynthSummary summary = WriteSyntheticSequence(config, dir);
  EXPECT_EQ(summary.frames, 6);
  EXPECT_GT(summary.frames_per_second, 0);
  EXPECT_GT(summary.min_depth_m, 0.3);
  EXPECT_LT(summary.max_depth_m, 12);
  EXPECT_DOUBLE_EQ(summary.valid_depth_fraction, 1.0);
  for (const char* f : {"rgb.txt", "depth.txt", "groundtruth.txt", "intrinsics.txt"}) {
    EXPECT_TRUE(FileExists(JoinPath(dir, f))) << f;
  }
  EXPECT_EQ(ListDirectory(JoinPath(dir, "rgb")).size(), 6u);
  EXPECT_EQ(ListDirectory(JoinPath(dir, "depth")).size(), 6u);

  // intrinsics.txt: fx fy cx cy width height.
  std::istringstream in(ReadTextFile(JoinPath(dir, "intrinsics.txt")));
  double fx, fy, cx, cy;
  int w, h;
  ASSERT_TRUE(in >> fx >> fy >> cx >> cy >> w >> h);
  const PinholeCamera cam = config.Camera();
  EXPECT_DOUBLE_EQ(fx, cam.fx());
  EXPECT_DOUBLE_EQ(cy, cam.cy());
  EXPECT_EQ(w, 80);
  EXPECT_EQ(h, 60);

  // rgb.txt / depth.txt list the frames with their timestamps; the ground truth
  // matches the trajectory; the 16-bit depth round-trips to 0.2 mm.
  const SyntheticScene scene = SyntheticScene::Generate(config, config.seed);
  const Trajectory expected = scene.MakeTrajectory(config);
  const Trajectory gt = ReadTumTrajectory(JoinPath(dir, "groundtruth.txt"));
  ASSERT_EQ(gt.size(), expected.size());
  std::istringstream rgb_txt(ReadTextFile(JoinPath(dir, "rgb.txt")));
  std::istringstream depth_txt(ReadTextFile(JoinPath(dir, "depth.txt")));
  std::string line;
  std::vector<std::pair<double, std::string>> rgb_files, depth_files;
  while (std::getline(rgb_txt, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream l(line);
    double t;
    std::string name;
    l >> t >> name;
    rgb_files.emplace_back(t, name);
  }
  while (std::getline(depth_txt, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream l(line);
    double t;
    std::string name;
    l >> t >> name;
    depth_files.emplace_back(t, name);
  }
  ASSERT_EQ(rgb_files.size(), 6u);
  ASSERT_EQ(depth_files.size(), 6u);
  for (size_t i = 0; i < gt.size(); ++i) {
    EXPECT_NEAR(gt[i].timestamp, expected[i].timestamp, 1e-6);
    EXPECT_NEAR(rgb_files[i].first, expected[i].timestamp, 1e-6);
    EXPECT_LT(
        (gt[i].world_from_cam.translation() - expected[i].world_from_cam.translation()).norm(),
        1e-5);
    const RgbdFrame frame = scene.Render(cam, expected[i].world_from_cam);
    const cv::Mat depth = ReadDepth16(JoinPath(dir, depth_files[i].second), 5000);
    const cv::Mat rgb = ReadRgb(JoinPath(dir, rgb_files[i].second));
    EXPECT_LE(cv::norm(depth, frame.depth, cv::NORM_INF), 0.5 / 5000 + 1e-6);
    EXPECT_EQ(cv::norm(rgb, frame.rgb, cv::NORM_INF), 0);
  }

  // The dataset readers read it back as a TUM sequence with poses and intrinsics.
  const auto sequence = OpenSequence(dir);
  EXPECT_EQ(sequence->Format(), "tum");
  ASSERT_EQ(sequence->size(), 6u);
  EXPECT_TRUE(sequence->HasGroundTruthPoses());
  EXPECT_TRUE(sequence->HasDepth());
  EXPECT_NEAR(sequence->Camera().fx(), cam.fx(), 1e-9);
  EXPECT_NEAR(sequence->Camera().cx(), cam.cx(), 1e-9);
  EXPECT_EQ(sequence->Camera().width(), 80);
  for (size_t i : {size_t{0}, size_t{5}}) {
    const RgbdFrame read = sequence->Frame(i);
    const RgbdFrame frame = scene.Render(cam, expected[i].world_from_cam);
    EXPECT_NEAR(read.timestamp, expected[i].timestamp, 1e-6);
    EXPECT_LE(cv::norm(read.depth, frame.depth, cv::NORM_INF), 0.5 / 5000 + 1e-6);
    EXPECT_EQ(cv::norm(read.rgb, frame.rgb, cv::NORM_INF), 0);
    ASSERT_TRUE(read.world_from_cam.has_value());
    EXPECT_LT(
        (read.world_from_cam->translation() - expected[i].world_from_cam.translation()).norm(),
        1e-5);
    EXPECT_LT(Eigen::AngleAxisd(read.world_from_cam->linear().transpose() *
                                expected[i].world_from_cam.linear())
                  .angle(),
              1e-5);
  }
}

TEST(SyntheticScene, LightBufferShadowsMatchBruteForce) {
  SynthConfig config = SmallConfig();
  config.max_lights = 3;
  for (int seed : {6, 9}) {
    SyntheticScene::Impl scene = *SyntheticScene::Generate(config, seed).impl_for_testing();
    ASSERT_FALSE(scene.light_buffers.empty());
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<int> casters;
    for (size_t i = 0; i < scene.primitives.size(); ++i)
      if (scene.primitives[i].casts_shadow) casters.push_back(static_cast<int>(i));
    EXPECT_LT(casters.size(), scene.primitives.size());  // flat things do not cast
    int occluded = 0, total = 0;
    for (int k = 0; k < 4000; ++k) {
      const Eigen::Vector3d p(u(rng) * scene.room.x(), u(rng) * scene.room.y(),
                              u(rng) * scene.room.z());
      for (int l = 0; l < static_cast<int>(scene.lights.size()); ++l) {
        const Eigen::Vector3d d = scene.lights[l].position_in_world - p;
        synth::Hit hit;
        const bool brute = scene.Intersect(p, d, 1e-9, 1 - 1e-6, &casters, &hit);
        EXPECT_EQ(scene.Occluded(p, l), brute) << "seed " << seed << " point " << p.transpose();
        occluded += brute;
        ++total;
      }
    }
    // Both cases occur, so the comparison means something.
    EXPECT_GT(occluded, total / 50);
    EXPECT_LT(occluded, total - total / 50);
  }
}

}  // namespace
}  // namespace s2d
