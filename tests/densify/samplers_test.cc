#include <cmath>
#include <random>
#include <set>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "s2d/core/error.h"
#include "s2d/densify/sparse_depth.h"

namespace s2d {
namespace {

// A smooth positive depth ramp, 1..5 m.
cv::Mat Ramp(int rows, int cols) {
  cv::Mat depth(rows, cols, CV_32F);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) depth.at<float>(r, c) = 1.f + 4.f * (r + c) / (rows + cols);
  return depth;
}

// Random textured image (8x8 blocks of random grey) so that ORB finds corners.
cv::Mat Texture(int rows, int cols, unsigned seed) {
  std::mt19937 rng(seed);
  cv::Mat small(rows / 8 + 1, cols / 8 + 1, CV_8UC3);
  for (int r = 0; r < small.rows; ++r)
    for (int c = 0; c < small.cols; ++c) {
      const uint8_t v = static_cast<uint8_t>(rng() % 256);
      small.at<cv::Vec3b>(r, c) = cv::Vec3b(v, v, v);
    }
  cv::Mat big;
  cv::resize(small, big, cv::Size(small.cols * 8, small.rows * 8), 0, 0, cv::INTER_NEAREST);
  return big(cv::Rect(0, 0, cols, rows)).clone();
}

SamplerOptions Options(const std::string& method, int m) {
  SamplerOptions o;
  o.method = method;
  o.num_samples = m;
  return o;
}

// Every sample sits on a valid pixel and carries that pixel's depth (no noise).
void ExpectSamplesAreGroundTruth(const cv::Mat& sparse, const cv::Mat& depth) {
  ASSERT_EQ(sparse.type(), CV_32F);
  ASSERT_EQ(sparse.size(), depth.size());
  for (int r = 0; r < sparse.rows; ++r)
    for (int c = 0; c < sparse.cols; ++c) {
      const float s = sparse.at<float>(r, c);
      if (s == 0) continue;
      ASSERT_GT(depth.at<float>(r, c), 0) << "sample on an invalid pixel " << r << "," << c;
      ASSERT_EQ(s, depth.at<float>(r, c));
    }
}

TEST(Samplers, UniformCountIsBinomialAroundM) {
  const cv::Mat depth = Ramp(240, 320);
  const int m = 200;
  const double n = depth.total(), p = m / n, sigma = std::sqrt(n * p * (1 - p));
  double sum = 0;
  const int kRuns = 20;
  for (int seed = 0; seed < kRuns; ++seed) {
    const cv::Mat sparse = SampleSparseDepth(depth, cv::Mat(), Options("uniform", m), seed);
    const int count = CountSamples(sparse);
    EXPECT_NEAR(count, m, 5 * sigma) << "seed " << seed;
    sum += count;
  }
  // Mean of 20 binomials: standard deviation sigma / sqrt(20).
  EXPECT_NEAR(sum / kRuns, m, 4 * sigma / std::sqrt(kRuns));
}

TEST(Samplers, UniformUsesOnlyValidPixelsAndScalesP) {
  cv::Mat depth = Ramp(120, 160);
  depth(cv::Rect(0, 0, 80, 120)).setTo(0);  // left half invalid
  depth.at<float>(10, 100) = std::numeric_limits<float>::quiet_NaN();
  const cv::Mat sparse = SampleSparseDepth(depth, cv::Mat(), Options("uniform", 500), 7);
  ExpectSamplesAreGroundTruth(sparse, depth);
  EXPECT_EQ(sparse.at<float>(10, 100), 0);
  // p = m / n_valid, so the count is still around m (sigma ~ 21).
  EXPECT_NEAR(CountSamples(sparse), 500, 110);
  EXPECT_EQ(cv::countNonZero(sparse(cv::Rect(0, 0, 80, 120))), 0);
}

TEST(Samplers, ExactGivesExactlyM) {
  cv::Mat depth = Ramp(100, 100);
  depth.rowRange(0, 50).setTo(0);
  for (int seed = 0; seed < 5; ++seed) {
    const cv::Mat sparse = SampleSparseDepth(depth, cv::Mat(), Options("exact", 321), seed);
    EXPECT_EQ(CountSamples(sparse), 321);
    ExpectSamplesAreGroundTruth(sparse, depth);
  }
  // Fewer valid pixels than m: all of them.
  const cv::Mat all = SampleSparseDepth(depth, cv::Mat(), Options("exact", 100000), 1);
  EXPECT_EQ(CountSamples(all), 50 * 100);
  EXPECT_EQ(CountSamples(SampleSparseDepth(depth, cv::Mat(), Options("exact", 0), 1)), 0);
}

TEST(Samplers, ExactIsSpreadUniformly) {
  // Quadrant counts of many draws stay near a quarter each.
  const cv::Mat depth = Ramp(100, 100);
  int quadrant[4] = {0, 0, 0, 0};
  for (int seed = 0; seed < 50; ++seed) {
    const cv::Mat sparse = SampleSparseDepth(depth, cv::Mat(), Options("exact", 200), seed);
    for (int r = 0; r < 100; ++r)
      for (int c = 0; c < 100; ++c)
        if (sparse.at<float>(r, c) > 0) ++quadrant[(r >= 50) * 2 + (c >= 50)];
  }
  for (int q : quadrant) EXPECT_NEAR(q, 2500, 250);  // sigma ~ 43
}

TEST(Samplers, SeededDeterministicAndSeedsDiffer) {
  const cv::Mat depth = Ramp(120, 160);
  const cv::Mat rgb = Texture(120, 160, 3);
  for (const std::string& method : SamplerMethods()) {
    SCOPED_TRACE(method);
    const SamplerOptions o = Options(method, 150);
    const cv::Mat a = SampleSparseDepth(depth, rgb, o, 42);
    const cv::Mat b = SampleSparseDepth(depth, rgb, o, 42);
    EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0);
    EXPECT_GT(CountSamples(a), 0);
    if (method == "uniform" || method == "exact" || method == "lidar") {
      const cv::Mat c = SampleSparseDepth(depth, rgb, o, 43);
      EXPECT_GT(cv::norm(a, c, cv::NORM_INF), 0);
    }
  }
}

TEST(Samplers, OrbSamplesCornersWithValidDepth) {
  cv::Mat depth = Ramp(240, 320);
  depth(cv::Rect(0, 0, 320, 60)).setTo(0);
  const cv::Mat rgb = Texture(240, 320, 5);
  const cv::Mat sparse = SampleSparseDepth(depth, rgb, Options("orb", 200), 1);
  ExpectSamplesAreGroundTruth(sparse, depth);
  const int count = CountSamples(sparse);
  EXPECT_LE(count, 200);
  EXPECT_GE(count, 100);  // a random block texture has plenty of corners
  // A flat image has no corners: no samples.
  const cv::Mat flat(240, 320, CV_8UC3, cv::Scalar(128, 128, 128));
  EXPECT_EQ(CountSamples(SampleSparseDepth(depth, flat, Options("orb", 200), 1)), 0);
}

// The VO's bucketing: texture only in the left quarter still gives samples
// only there (no texture, no corners), but texture everywhere with a much
// stronger patch gives samples in every grid cell, where "orb" crowds into the
// strong patch.
TEST(Samplers, VoSpreadsCornersOverTheBucketGridWhereOrbClusters) {
  const cv::Mat depth = Ramp(240, 320);
  cv::Mat rgb = Texture(240, 320, 7);
  // Weak texture everywhere (contrast / 4), full contrast in the top-left cell.
  cv::Mat weak = rgb / 4 + cv::Scalar(96, 96, 96);
  rgb(cv::Rect(0, 0, 40, 40)).copyTo(weak(cv::Rect(0, 0, 40, 40)));
  auto cells_hit = [](const cv::Mat& sparse) {
    std::set<int> cells;
    for (int r = 0; r < sparse.rows; ++r)
      for (int c = 0; c < sparse.cols; ++c)
        if (sparse.at<float>(r, c) > 0) cells.insert((r * 6 / sparse.rows) * 8 + c * 8 / sparse.cols);
    return cells.size();
  };
  const cv::Mat vo = SampleSparseDepth(depth, weak, Options("vo", 96), 1);
  const cv::Mat orb = SampleSparseDepth(depth, weak, Options("orb", 96), 1);
  ExpectSamplesAreGroundTruth(vo, depth);
  EXPECT_GE(CountSamples(vo), 80);
  EXPECT_GE(cells_hit(vo), 40u);  // of 48
  EXPECT_LT(cells_hit(orb), cells_hit(vo));
  // No texture: no corners, no samples, as with orb.
  const cv::Mat flat(240, 320, CV_8UC3, cv::Scalar(128, 128, 128));
  EXPECT_EQ(CountSamples(SampleSparseDepth(depth, flat, Options("vo", 200), 1)), 0);
}

TEST(Samplers, AMixDrawsEveryMethodAndCountsLogUniformly) {
  const cv::Mat depth = Ramp(240, 320);
  const cv::Mat rgb = Texture(240, 320, 9);
  SamplerOptions o = Options("exact+lidar", 50);
  o.num_samples_max = 1000;
  std::vector<double> logs;
  int on_beams_only = 0;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    const cv::Mat sparse = SampleSparseDepth(depth, rgb, o, seed);
    const int n = CountSamples(sparse);
    ASSERT_GE(n, 40) << seed;  // lidar rounds up to whole beams, exact is exact
    ASSERT_LE(n, 1064) << seed;
    logs.push_back(std::log(n));
    // lidar's samples lie on at most 64 rows; exact's on many more.
    int rows = 0;
    for (int r = 0; r < sparse.rows; ++r) rows += cv::countNonZero(sparse.row(r)) > 0;
    on_beams_only += n > 200 && rows <= 64;
  }
  // Log-uniform on [50, 1000]: the mean log is the log of sqrt(50 * 1000) = 224.
  double mean = 0;
  for (double l : logs) mean += l / logs.size();
  EXPECT_NEAR(std::exp(mean), 224, 40);
  EXPECT_GT(on_beams_only, 20);  // lidar was drawn
  EXPECT_LT(on_beams_only, 100);  // and exact too (about half each, of the larger counts)
  // The same seed, the same draw.
  EXPECT_EQ(cv::norm(SampleSparseDepth(depth, rgb, o, 5), SampleSparseDepth(depth, rgb, o, 5),
                     cv::NORM_INF), 0);
}

TEST(Samplers, RelativeDepthNoiseGrowsWithDepth) {
  const cv::Mat depth = Ramp(240, 320);
  SamplerOptions o = Options("exact", 4000);
  o.depth_noise_rel = 0.02;
  const cv::Mat sparse = SampleSparseDepth(depth, cv::Mat(), o, 4);
  double sum2 = 0;
  int n = 0;
  for (int r = 0; r < sparse.rows; ++r)
    for (int c = 0; c < sparse.cols; ++c)
      if (sparse.at<float>(r, c) > 0) {
        const double rel = sparse.at<float>(r, c) / depth.at<float>(r, c) - 1;
        sum2 += rel * rel;
        ++n;
      }
  ASSERT_EQ(n, 4000);
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.02, 0.002);
}

TEST(Samplers, DepthNoiseHasTheRequestedSpread) {
  const cv::Mat depth = Ramp(240, 320);
  SamplerOptions o = Options("exact", 2000);
  o.depth_noise_std_m = 0.05;
  const cv::Mat sparse = SampleSparseDepth(depth, cv::Mat(), o, 3);
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int r = 0; r < sparse.rows; ++r)
    for (int c = 0; c < sparse.cols; ++c)
      if (sparse.at<float>(r, c) > 0) {
        const double e = sparse.at<float>(r, c) - depth.at<float>(r, c);
        sum += e;
        sum2 += e * e;
        ++n;
      }
  ASSERT_EQ(n, 2000);
  EXPECT_NEAR(sum / n, 0, 0.005);
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.05, 0.005);
}

TEST(Samplers, EdgeSamplesConcentrateOnImageEdges) {
  const cv::Mat depth = Ramp(120, 160);
  cv::Mat rgb(120, 160, CV_8UC3, cv::Scalar(30, 30, 30));
  rgb.colRange(80, 160).setTo(cv::Scalar(220, 220, 220));  // one vertical edge at x = 80
  const cv::Mat sparse = SampleSparseDepth(depth, rgb, Options("edge", 300), 9);
  EXPECT_EQ(CountSamples(sparse), 300);
  ExpectSamplesAreGroundTruth(sparse, depth);
  for (int r = 0; r < sparse.rows; ++r)
    for (int c = 0; c < sparse.cols; ++c)
      if (sparse.at<float>(r, c) > 0) EXPECT_NEAR(c, 79.5, 4) << r << "," << c;
}

TEST(Samplers, LidarLiesOnEvenlySpacedBeams) {
  const cv::Mat depth = Ramp(240, 320);
  SamplerOptions o = Options("lidar", 1600);
  o.lidar_beams = 16;
  const cv::Mat sparse = SampleSparseDepth(depth, cv::Mat(), o, 2);
  ExpectSamplesAreGroundTruth(sparse, depth);
  std::set<int> rows;
  for (int r = 0; r < sparse.rows; ++r)
    if (cv::countNonZero(sparse.row(r)) > 0) {
      rows.insert(r);
      EXPECT_EQ(cv::countNonZero(sparse.row(r)), 100);  // 1600 / 16 per beam
    }
  ASSERT_EQ(rows.size(), 16u);
  std::vector<int> v(rows.begin(), rows.end());
  for (size_t i = 1; i < v.size(); ++i) EXPECT_EQ(v[i] - v[i - 1], 15);  // 240 / 16
}

TEST(Samplers, BadMixesAndCountRangesThrow) {
  SamplerOptions o = Options("uniform+bogus", 50);
  EXPECT_THROW(o.Check(), Error);
  o = Options("uniform+", 50);
  EXPECT_THROW(o.Check(), Error);
  o = Options("uniform+orb", 50);
  o.num_samples_max = 20;
  EXPECT_THROW(o.Check(), Error);
  o.num_samples_max = 1000;
  EXPECT_NO_THROW(o.Check());
  o.depth_noise_rel = -0.1;
  EXPECT_THROW(o.Check(), Error);
}

TEST(Samplers, BadOptionsAndInputsThrow) {
  const cv::Mat depth = Ramp(20, 20);
  EXPECT_THROW(SampleSparseDepth(depth, cv::Mat(), Options("poisson", 10), 0), Error);
  EXPECT_THROW(SampleSparseDepth(depth, cv::Mat(), Options("uniform", -1), 0), Error);
  EXPECT_THROW(SampleSparseDepth(depth, cv::Mat(), Options("orb", 10), 0), Error);  // no rgb
  EXPECT_THROW(SampleSparseDepth(depth, Texture(10, 20, 1), Options("edge", 10), 0), Error);
  cv::Mat depth16;
  depth.convertTo(depth16, CV_16U, 1000);
  EXPECT_THROW(SampleSparseDepth(depth16, cv::Mat(), Options("uniform", 10), 0), Error);
  try {
    Options("poisson", 10).Check();
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("method"), std::string::npos) << e.what();
  }
}

TEST(SparseDepthFromPoints, MatchesCameraProjectionAndNearestWins) {
  const PinholeCamera camera(300, 310, 160.3, 119.7, 320, 240, Distortion{0.1, -0.05, 0.001, 0.002, 0});
  Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
  world_from_cam.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1, 0.1).normalized()).matrix();
  world_from_cam.translation() = Eigen::Vector3d(0.5, -0.2, 1.0);

  std::mt19937 rng(11);
  std::uniform_real_distribution<double> uni(-1, 1);
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> points_in_cam;
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d p_cam(uni(rng) * 1.5, uni(rng) * 1.2, 2 + uni(rng));
    points_in_cam.push_back(p_cam);
    points.push_back(world_from_cam * p_cam);
  }
  // Behind the camera: dropped.
  points.push_back(world_from_cam * Eigen::Vector3d(0, 0, -2));
  // Two points on one ray: the nearer wins, whatever the order.
  const Eigen::Vector3d ray(0.05, -0.03, 1);
  points.push_back(world_from_cam * (3.0 * ray));
  points.push_back(world_from_cam * (1.5 * ray));
  points.push_back(world_from_cam * (2.5 * ray));

  const cv::Mat sparse = SparseDepthFromPoints(points, world_from_cam, camera);
  ASSERT_EQ(sparse.size(), cv::Size(320, 240));
  int checked = 0;
  for (const Eigen::Vector3d& p : points_in_cam) {
    Eigen::Vector2d px;
    if (!camera.Project(p, &px)) continue;
    const int c = static_cast<int>(std::lround(px.x())), r = static_cast<int>(std::lround(px.y()));
    if (r < 0 || c < 0 || r >= 240 || c >= 320) continue;
    // Collisions among the random points are possible: the stored depth is <= ours.
    EXPECT_LE(sparse.at<float>(r, c), static_cast<float>(p.z()) + 1e-6f);
    EXPECT_GT(sparse.at<float>(r, c), 0);
    ++checked;
  }
  EXPECT_GT(checked, 100);
  const Eigen::Vector2d ray_px = camera.Project(ray);
  EXPECT_FLOAT_EQ(sparse.at<float>(static_cast<int>(std::lround(ray_px.y())),
                                   static_cast<int>(std::lround(ray_px.x()))),
                  1.5f);
  EXPECT_LE(CountSamples(sparse), checked + 1);

  // A target resolution is a resized camera: the same point lands at scaled pixels.
  const PinholeCamera half = camera.Resized(160, 120);
  const cv::Mat small = SparseDepthFromPoints(points, world_from_cam, half);
  ASSERT_EQ(small.size(), cv::Size(160, 120));
  const Eigen::Vector2d half_px = half.Project(ray);
  EXPECT_FLOAT_EQ(small.at<float>(static_cast<int>(std::lround(half_px.y())),
                                  static_cast<int>(std::lround(half_px.x()))),
                  1.5f);
}

// OpenCV's ORB asserts on a frame smaller than its patch; the sampler says so.
TEST(Samplers, OrbOnATinyFrameIsAClearError) {
  const cv::Mat depth(1, 1, CV_32F, cv::Scalar(1.f));
  const cv::Mat rgb(1, 1, CV_8UC3, cv::Scalar::all(100));
  SamplerOptions o;
  o.method = "orb";
  o.num_samples = 10;
  try {
    SampleSparseDepth(depth, rgb, o, 1);
    FAIL() << "no error for a 1x1 frame";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("orb: the 1x1 frame is smaller"), std::string::npos)
        << e.what();
  }
}

// A sloped wall of samples on a 10 px grid, a foreground box of 12 samples,
// and wrong depths: lone ones and a pair side by side.
TEST(Samplers, IsolatedSamplesAreTheLoneWrongDepths) {
  std::vector<Eigen::Vector2d> pixels;
  std::vector<double> depths;
  const auto add = [&](double x, double y, double z) {
    pixels.emplace_back(x, y);
    depths.push_back(z);
    return pixels.size() - 1;
  };
  for (int y = 5; y < 120; y += 10)
    for (int x = 5; x < 160; x += 10) add(x, y, 2.0 + 0.01 * x);  // 2.05 .. 3.55 m
  std::vector<size_t> box;
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 4; ++x) box.push_back(add(42 + 10 * x, 42 + 10 * y, 1.0));
  const size_t far = add(100, 90, 7.0), near = add(130, 20, 0.9), mild = add(20, 100, 2.2 * 1.25);
  const size_t pair_a = add(60, 100, 6.0), pair_b = add(61, 101, 6.1);

  const std::vector<bool> isolated = IsolatedSamples(pixels, depths, 6, 0.1);
  ASSERT_EQ(isolated.size(), pixels.size());
  EXPECT_TRUE(isolated[far]);
  EXPECT_TRUE(isolated[near]);
  EXPECT_TRUE(isolated[mild]);  // 25 % off, beyond the 10 % tolerance
  // Each of the pair agrees with the other (the filter's limit: a thin object
  // has few samples too), and every sample of the box agrees with the box.
  EXPECT_FALSE(isolated[pair_a]);
  EXPECT_FALSE(isolated[pair_b]);
  for (size_t i : box) EXPECT_FALSE(isolated[i]) << "box sample " << i;
  size_t flagged = 0;
  for (bool b : isolated) flagged += b;
  EXPECT_EQ(flagged, 3u);  // nothing of the wall either

  // A looser tolerance keeps the mild one.
  EXPECT_FALSE(IsolatedSamples(pixels, depths, 6, 0.3)[mild]);
  // Too few samples to judge; bad arguments.
  EXPECT_EQ(IsolatedSamples({{1, 1}, {5, 5}}, {1.0, 9.0}, 6, 0.1), std::vector<bool>(2, false));
  EXPECT_THROW(IsolatedSamples(pixels, depths, 0, 0.1), Error);
  EXPECT_THROW(IsolatedSamples(pixels, depths, 6, 0), Error);
  EXPECT_THROW(IsolatedSamples({{1, 1}}, {}, 6, 0.1), Error);
  EXPECT_THROW(IsolatedSamples({{1, 1}}, {-1.0}, 6, 0.1), Error);
}

}  // namespace
}  // namespace s2d
