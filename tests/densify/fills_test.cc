#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "s2d/core/camera.h"
#include "s2d/core/error.h"
#include "s2d/core/image_io.h"
#include "s2d/core/metrics.h"
#include "s2d/densify/depth_predictor.h"
#include "s2d/densify/sparse_depth.h"
#include "testing/testing.h"

namespace s2d {
namespace {

const std::vector<std::string> kFills = {"nearest", "delaunay", "ipbasic", "bilateral"};

std::unique_ptr<DepthPredictor> MakeFill(const std::string& backend, double max_distance = 0) {
  DepthPredictorOptions o;
  o.backend = backend;
  o.max_distance_to_sample_px = max_distance;
  return DepthPredictor::Create(o);
}

cv::Mat Samples(cv::Size size, const std::vector<std::pair<cv::Point, float>>& samples) {
  cv::Mat sparse = cv::Mat::zeros(size, CV_32F);
  for (const auto& [p, d] : samples) {
    CV_Assert(cv::Rect(cv::Point(), size).contains(p));
    sparse.at<float>(p) = d;
  }
  return sparse;
}

// Depth of the plane n . X = offset seen by `camera`: z = offset / (n . K^-1 [u v 1]).
cv::Mat PlaneDepth(const PinholeCamera& camera, const Eigen::Vector3d& n, double offset) {
  cv::Mat depth(camera.height(), camera.width(), CV_32F);
  for (int r = 0; r < depth.rows; ++r)
    for (int c = 0; c < depth.cols; ++c) {
      const Eigen::Vector3d ray((c - camera.cx()) / camera.fx(), (r - camera.cy()) / camera.fy(), 1);
      depth.at<float>(r, c) = static_cast<float>(offset / n.dot(ray));
    }
  return depth;
}

// A smooth curved surface, 1.5..3.5 m, and a colour image that follows it.
void SmoothScene(int rows, int cols, cv::Mat* depth, cv::Mat* rgb) {
  *depth = cv::Mat(rows, cols, CV_32F);
  *rgb = cv::Mat(rows, cols, CV_8UC3);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const float z = 2.5f + 0.6f * std::sin(c / 37.f) * std::cos(r / 29.f) + 0.4f * r / rows;
      depth->at<float>(r, c) = z;
      const uint8_t v = cv::saturate_cast<uint8_t>(60 * z);
      rgb->at<cv::Vec3b>(r, c) = cv::Vec3b(v, v, 255 - v);
    }
}

double Rmse(const cv::Mat& pred, const cv::Mat& gt, const cv::Mat& mask = cv::Mat()) {
  return ComputeDepthMetrics(pred, gt, mask).rmse;
}

TEST(TrustedRegion, ConvexHullOfATriangle) {
  const cv::Mat sparse = Samples({120, 120}, {{{10, 10}, 1.f}, {{100, 10}, 2.f}, {{10, 100}, 3.f}});
  const cv::Mat mask = TrustedRegion(sparse);
  ASSERT_EQ(mask.type(), CV_8U);
  EXPECT_EQ(mask.at<uint8_t>(30, 30), 255);   // inside
  EXPECT_EQ(mask.at<uint8_t>(10, 10), 255);   // a vertex
  EXPECT_EQ(mask.at<uint8_t>(90, 90), 0);     // beyond the hypotenuse
  EXPECT_EQ(mask.at<uint8_t>(5, 50), 0);      // above the top edge
  EXPECT_EQ(mask.at<uint8_t>(56, 56), 0);     // just outside x + y = 110
  EXPECT_EQ(mask.at<uint8_t>(54, 54), 255);   // just inside
  // Area: 91 * 91 / 2 plus the boundary pixels, within a boundary's worth.
  EXPECT_NEAR(cv::countNonZero(mask), 91.0 * 91.0 / 2, 3 * 91);
}

TEST(TrustedRegion, DegenerateSampleSetsGiveNothing) {
  EXPECT_EQ(cv::countNonZero(TrustedRegion(cv::Mat::zeros(50, 50, CV_32F))), 0);
  EXPECT_EQ(cv::countNonZero(TrustedRegion(Samples({50, 50}, {{{5, 5}, 1.f}, {{40, 30}, 1.f}}))), 0);
  // Collinear.
  EXPECT_EQ(cv::countNonZero(TrustedRegion(
                Samples({50, 50}, {{{5, 5}, 1.f}, {{20, 20}, 1.f}, {{40, 40}, 1.f}}))),
            0);
  EXPECT_THROW(TrustedRegion(cv::Mat::zeros(50, 50, CV_16U)), Error);
}

TEST(TrustedRegion, DistanceCapRemovesPixelsFarFromSamples) {
  const cv::Mat sparse = Samples(
      {120, 120}, {{{20, 20}, 1.f}, {{100, 20}, 1.f}, {{20, 100}, 1.f}, {{100, 100}, 1.f}});
  const cv::Mat hull = TrustedRegion(sparse);
  const cv::Mat capped = TrustedRegion(sparse, 30);
  EXPECT_EQ(hull.at<uint8_t>(60, 60), 255);    // centre: 56.6 px from every sample
  EXPECT_EQ(capped.at<uint8_t>(60, 60), 0);
  EXPECT_EQ(capped.at<uint8_t>(30, 30), 255);  // 14 px from a sample
  EXPECT_EQ(capped.at<uint8_t>(20, 49), 255);  // 29 px
  EXPECT_EQ(capped.at<uint8_t>(20, 51), 0);    // 31 px
  EXPECT_EQ(capped.at<uint8_t>(10, 10), 0);    // outside the hull even though close
  // The cap only removes.
  EXPECT_EQ(cv::countNonZero(capped & ~hull), 0);
}

TEST(Fills, DelaunayIsExactForAPlaneInsideTheHull) {
  // Interpolating inverse depth is exact for a plane under perspective; plain
  // depth interpolation would not be (checked below as a control).
  const PinholeCamera camera = PinholeCamera::NyuColorUndistorted().Resized(304, 228);
  const cv::Mat depth = PlaneDepth(camera, Eigen::Vector3d(0.3, -0.5, 1).normalized(), 2.0);
  double lo, hi;
  cv::minMaxLoc(depth, &lo, &hi);
  ASSERT_GT(lo, 0.5);
  ASSERT_GT(hi / lo, 1.5);  // a strongly slanted plane
  SamplerOptions so;
  so.num_samples = 200;
  const cv::Mat sparse = SampleSparseDepth(depth, cv::Mat(), so, 4);
  const DensePrediction pred = MakeFill("delaunay")->Predict(cv::Mat(), sparse);
  ASSERT_GT(cv::countNonZero(pred.trusted), 0.6 * depth.total());
  cv::Mat rel_error = cv::abs(pred.depth - depth) / depth;
  double max_rel = 0;
  cv::minMaxLoc(rel_error, nullptr, &max_rel, nullptr, nullptr, pred.trusted);
  EXPECT_LT(max_rel, 1e-5);

  // Control: linear interpolation of depth itself is visibly wrong on this plane,
  // so the test above can fail.
  cv::Mat inverse_sparse = cv::Mat::zeros(sparse.size(), CV_32F);
  cv::divide(1.0, sparse, inverse_sparse);
  inverse_sparse.setTo(0, sparse == 0);
  const cv::Mat interp_inverse_of_depth = MakeFill("delaunay")->PredictDepth(cv::Mat(), inverse_sparse);
  // Delaunay on 1/sparse interpolates 1/(1/z) = z linearly: the depth-linear variant.
  cv::Mat depth_linear;
  cv::divide(1.0, interp_inverse_of_depth, depth_linear);
  cv::Mat control_error = cv::abs(depth_linear - depth) / depth;
  double control_max = 0;
  cv::minMaxLoc(control_error, nullptr, &control_max, nullptr, nullptr, pred.trusted);
  EXPECT_GT(control_max, 1e-3);
}

TEST(Fills, NearestTakesTheNearestSample) {
  std::mt19937 rng(5);
  cv::Mat sparse = cv::Mat::zeros(100, 130, CV_32F);
  std::vector<std::pair<cv::Point, float>> samples;
  for (int i = 0; i < 40; ++i) {
    const cv::Point p(rng() % 130, rng() % 100);
    const float d = 1.f + (rng() % 1000) / 100.f;
    sparse.at<float>(p) = d;
  }
  for (int r = 0; r < 100; ++r)
    for (int c = 0; c < 130; ++c)
      if (sparse.at<float>(r, c) > 0) samples.push_back({{c, r}, sparse.at<float>(r, c)});
  const cv::Mat dense = MakeFill("nearest")->PredictDepth(cv::Mat(), sparse);
  for (int r = 0; r < 100; r += 3)
    for (int c = 0; c < 130; c += 3) {
      // The output must be the depth of a sample at most ~1 px farther than the nearest.
      double best = 1e9;
      for (const auto& s : samples) best = std::min(best, std::hypot(s.first.x - c, s.first.y - r));
      bool ok = false;
      for (const auto& s : samples)
        ok |= s.second == dense.at<float>(r, c) &&
              std::hypot(s.first.x - c, s.first.y - r) <= best + 1.0;
      EXPECT_TRUE(ok) << r << "," << c;
    }
  for (const auto& s : samples) EXPECT_EQ(dense.at<float>(s.first), s.second);
}

TEST(Fills, AllFillsAreDenseWithinRangeAndBeatAConstantOnASmoothScene) {
  cv::Mat depth, rgb;
  SmoothScene(228, 304, &depth, &rgb);
  SamplerOptions so;
  so.num_samples = 200;
  const cv::Mat sparse = SampleSparseDepth(depth, rgb, so, 1);
  double lo, hi;
  cv::minMaxLoc(sparse, nullptr, &hi);
  cv::minMaxLoc(sparse, &lo, nullptr, nullptr, nullptr, sparse > 0);
  const cv::Mat constant(depth.size(), CV_32F, cv::mean(sparse, sparse > 0)[0]);
  const double constant_rmse = Rmse(constant, depth);
  for (const std::string& backend : kFills) {
    SCOPED_TRACE(backend);
    const auto fill = MakeFill(backend);
    EXPECT_EQ(fill->Name(), backend);
    const DensePrediction pred = fill->Predict(rgb, sparse);
    ASSERT_EQ(pred.depth.size(), depth.size());
    ASSERT_EQ(pred.depth.type(), CV_32F);
    EXPECT_EQ(cv::countNonZero(pred.depth > 0), static_cast<int>(depth.total()));  // dense
    double plo, phi;
    cv::minMaxLoc(pred.depth, &plo, &phi);
    EXPECT_GE(plo, lo - 1e-4);
    EXPECT_LE(phi, hi + 1e-4);
    EXPECT_EQ(cv::countNonZero(pred.trusted != TrustedRegion(sparse)), 0);
    EXPECT_GE(pred.elapsed_ms, 0);
    const double rmse = Rmse(pred.depth, depth);
    EXPECT_LT(rmse, 0.5 * constant_rmse) << "rmse " << rmse << " constant " << constant_rmse;
  }
}

TEST(Fills, BilateralRespectsColourEdgesAtDepthEdges) {
  // Two fronto-parallel planes (1 m and 3 m) meeting along a wavy boundary, the
  // colour image showing that boundary: the colour guidance must help near it.
  const int rows = 228, cols = 304;
  cv::Mat depth(rows, cols, CV_32F), rgb(rows, cols, CV_8UC3);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const bool near = c < 150 + 25 * std::sin(r / 20.0);
      depth.at<float>(r, c) = near ? 1.f : 3.f;
      rgb.at<cv::Vec3b>(r, c) = near ? cv::Vec3b(200, 60, 40) : cv::Vec3b(40, 90, 200);
    }
  SamplerOptions so;
  so.num_samples = 200;
  const cv::Mat sparse = SampleSparseDepth(depth, rgb, so, 2);
  const double bilateral = Rmse(MakeFill("bilateral")->PredictDepth(rgb, sparse), depth);
  const double nearest = Rmse(MakeFill("nearest")->PredictDepth(rgb, sparse), depth);
  EXPECT_LT(bilateral, 0.7 * nearest) << bilateral << " vs " << nearest;
}

// A real NYU frame (nyu_five/<frame>) and uniform samples of its depth.
struct SampledNyuFrame {
  cv::Mat rgb, sparse;
};
SampledNyuFrame SampleNyuFrame(int frame, int num_samples, uint64_t seed) {
  const std::string name = std::to_string(frame);
  SampledNyuFrame f;
  f.rgb = ReadRgb(testing::SharedData("nyu_five/color/" + name + ".png"));
  const cv::Mat depth = ReadDepth16(testing::SharedData("nyu_five/depth/" + name + ".pgm"), 1000);
  SamplerOptions so;
  so.num_samples = num_samples;
  f.sparse = SampleSparseDepth(depth, f.rgb, so, seed);
  return f;
}

TEST(Fills, BilateralEqualsTheDirectWeightedSum) {
  // The fill's formula (bilateral.cc) summed directly over every sample, in
  // double, against the blocked, vectorised implementation: a real frame with
  // its own colours, so that the colour weights span their whole range.
  const auto [rgb, sparse] = SampleNyuFrame(2, 300, 4);
  const cv::Mat fill = MakeFill("bilateral")->PredictDepth(rgb, sparse);
  std::vector<cv::Point> at;
  cv::findNonZero(sparse > 0, at);
  ASSERT_GT(at.size(), 200u);
  const double sigma_s = std::sqrt(static_cast<double>(sparse.total()) / at.size());
  const double radius = 2.5 * sigma_s, sigma_c = 20.0;
  int compared = 0;
  double worst = 0;
  for (int r = 0; r < rgb.rows; r += 7) {
    for (int c = 0; c < rgb.cols; c += 5) {
      if (sparse.at<float>(r, c) > 0) continue;
      const cv::Vec3b p = rgb.at<cv::Vec3b>(r, c);
      double sum_w = 0, sum_wd = 0;
      for (const cv::Point& q : at) {
        const double d2 = (q.x - c) * (q.x - c) + (q.y - r) * (q.y - r);
        if (d2 > radius * radius) continue;
        const cv::Vec3b s = rgb.at<cv::Vec3b>(q);
        double colour2 = 0;
        for (int k = 0; k < 3; ++k) colour2 += (s[k] - p[k]) * (s[k] - p[k]);
        const double w =
            std::exp(-d2 / (2 * sigma_s * sigma_s) - colour2 / (2 * sigma_c * sigma_c));
        sum_w += w;
        sum_wd += w * sparse.at<float>(q);
      }
      if (sum_w < 1e-9) continue;  // the nearest-sample fallback decides there
      worst = std::max(worst, std::abs(fill.at<float>(r, c) - sum_wd / sum_w) / (sum_wd / sum_w));
      ++compared;
    }
  }
  EXPECT_GT(compared, 5000);
  EXPECT_LT(worst, 1e-4) << "largest relative difference over " << compared << " pixels";
}

TEST(Fills, BilateralGivesTheSameDepthOnOneThreadAndOnSeveral) {
  const auto [rgb, sparse] = SampleNyuFrame(1, 500, 3);
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const cv::Mat serial = MakeFill("bilateral")->PredictDepth(rgb, sparse);
  cv::setNumThreads(4);
  const cv::Mat parallel = MakeFill("bilateral")->PredictDepth(rgb, sparse);
  cv::setNumThreads(threads);
  EXPECT_EQ(cv::norm(serial, parallel, cv::NORM_INF), 0.0);
}

TEST(Fills, RealNyuFrameWith200UniformSamples) {
  // NYU frame 1 (a deep dining room, up to ~9 m), 200 uniform samples.
  const cv::Mat depth = ReadDepth16(testing::SharedData("nyu_five/depth/1.pgm"), 1000);
  const cv::Mat rgb = ReadRgb(testing::SharedData("nyu_five/color/1.png"));
  ASSERT_EQ(depth.size(), rgb.size());
  SamplerOptions so;
  so.num_samples = 200;
  const cv::Mat sparse = SampleSparseDepth(depth, rgb, so, 1);
  ASSERT_GT(CountSamples(sparse), 150);
  const cv::Mat constant(depth.size(), CV_32F, cv::mean(sparse, sparse > 0)[0]);
  const double constant_rmse = Rmse(constant, depth);
  for (const std::string& backend : kFills) {
    SCOPED_TRACE(backend);
    const DensePrediction pred = MakeFill(backend)->Predict(rgb, sparse);
    const double rmse = Rmse(pred.depth, depth);
    // Measured (seed 1): 0.58-0.67 m; a constant fill: 2.13 m.
    EXPECT_LT(rmse, 0.85) << "rmse " << rmse;
    EXPECT_LT(rmse, 0.4 * constant_rmse) << "rmse " << rmse << " constant " << constant_rmse;
  }
}

TEST(DepthPredictor, FactoryAndInputErrors) {
  const auto backends = DepthPredictor::AvailableBackends();
  for (const std::string& b : kFills)
    EXPECT_NE(std::find(backends.begin(), backends.end(), b), backends.end()) << b;
  DepthPredictorOptions bad;
  bad.backend = "magic";
  try {
    DepthPredictor::Create(bad);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("magic"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("delaunay"), std::string::npos) << e.what();
  }
  DepthPredictorOptions threads;
  threads.backend = "nearest";
  threads.num_threads = 0;
  EXPECT_THROW(DepthPredictor::Create(threads), Error);

  const auto delaunay = MakeFill("delaunay");
  EXPECT_FALSE(delaunay->NeedsRgb());
  const cv::Mat sparse = Samples({40, 30}, {{{5, 5}, 1.f}, {{20, 5}, 2.f}, {{5, 25}, 3.f}});
  EXPECT_NO_THROW(delaunay->Predict(cv::Mat(), sparse));
  cv::Mat sparse16;
  sparse.convertTo(sparse16, CV_16U, 1000);
  EXPECT_THROW(delaunay->Predict(cv::Mat(), sparse16), Error);
  EXPECT_THROW(delaunay->Predict(cv::Mat(), cv::Mat()), Error);
  const cv::Mat wrong_size(20, 20, CV_8UC3, cv::Scalar::all(0));
  try {
    delaunay->Predict(wrong_size, sparse);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("20x20"), std::string::npos) << e.what();
  }
  const cv::Mat grey(sparse.size(), CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(delaunay->Predict(grey, sparse), Error);
  const auto bilateral = MakeFill("bilateral");
  EXPECT_TRUE(bilateral->NeedsRgb());
  EXPECT_THROW(bilateral->Predict(cv::Mat(), sparse), Error);
}

TEST(DepthPredictor, NoSamplesAndBadValuesAreHandled) {
  cv::Mat sparse = cv::Mat::zeros(30, 40, CV_32F);
  const cv::Mat rgb(30, 40, CV_8UC3, cv::Scalar::all(100));
  for (const std::string& backend : kFills) {
    SCOPED_TRACE(backend);
    const DensePrediction pred = MakeFill(backend)->Predict(rgb, sparse);
    EXPECT_EQ(cv::countNonZero(pred.depth), 0);
    EXPECT_EQ(cv::countNonZero(pred.trusted), 0);
  }
  // NaN, inf and negative values are not samples.
  sparse.at<float>(3, 3) = 2.f;
  sparse.at<float>(10, 30) = std::numeric_limits<float>::quiet_NaN();
  sparse.at<float>(20, 5) = std::numeric_limits<float>::infinity();
  sparse.at<float>(25, 35) = -1.f;
  for (const std::string& backend : kFills) {
    SCOPED_TRACE(backend);
    const cv::Mat dense = MakeFill(backend)->PredictDepth(rgb, sparse);
    double lo, hi;
    cv::minMaxLoc(dense, &lo, &hi);
    EXPECT_NEAR(lo, 2.0, 1e-5);
    EXPECT_NEAR(hi, 2.0, 1e-5);
  }
}

// A network scales the frame to its input height: a 1x480 frame would become
// 304x145920 (a 1.2 GB tensor). Every backend refuses such a frame up front.
TEST(DepthPredictor, ExtremeAspectRatioIsAnError) {
  const auto nearest = MakeFill("nearest");
  cv::Mat narrow = cv::Mat::zeros(480, 1, CV_32F);
  narrow.at<float>(10, 0) = 1.f;
  try {
    nearest->Predict(cv::Mat(), narrow);
    FAIL() << "no error for a 1x480 frame";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("nearest: input: 1x480 frame has aspect ratio 480"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace s2d
