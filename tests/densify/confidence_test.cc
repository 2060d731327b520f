// Per-pixel confidence of a fill: distance to the nearest sample, the
// disagreement of the samples around a pixel and with a second fill, and the
// trusted region it limits.
#include <cmath>

#include <gtest/gtest.h>

#include "s2d/core/error.h"
#include "s2d/densify/depth_predictor.h"
#include "s2d/densify/evaluation.h"

namespace s2d {
namespace {

cv::Mat Grid(int step, float left_depth, float right_depth) {
  cv::Mat sparse(120, 160, CV_32F, cv::Scalar(0));
  for (int r = step / 2; r < sparse.rows; r += step)
    for (int c = step / 2; c < sparse.cols; c += step)
      sparse.at<float>(r, c) = c < sparse.cols / 2 ? left_depth : right_depth;
  return sparse;
}

TEST(DepthConfidence, HalvesWithDistanceAndWithDisagreeingSamples) {
  const cv::Mat flat = Grid(20, 2.f, 2.f);
  const cv::Mat c = DepthConfidence(flat, 10, 0.1, 31);
  ASSERT_EQ(c.type(), CV_32FC1);
  EXPECT_FLOAT_EQ(c.at<float>(10, 10), 1.f);  // on a sample
  // 10 px from the nearest sample: one half.
  EXPECT_NEAR(c.at<float>(20, 10), 0.5f, 1e-4f);
  // Diagonal between four samples (10 * sqrt 2 px away).
  EXPECT_NEAR(c.at<float>(20, 20), std::exp2(-std::sqrt(2.f)), 1e-3f);
  // A depth edge: samples 2 m on the left, 3 m on the right. Next to the edge
  // the window holds both: spread (3 - 2) / 3; far from it one side only.
  const cv::Mat edge = Grid(20, 2.f, 3.f);
  const cv::Mat ce = DepthConfidence(edge, 10, 0.1, 31);
  // (70, 80): 10 px from a sample of each side, both in the window.
  EXPECT_NEAR(ce.at<float>(70, 80), std::exp2(-(1.f + 1.f / 3 / 0.1f)), 1e-4f);
  EXPECT_FLOAT_EQ(ce.at<float>(70, 10), 1.f);
  EXPECT_FLOAT_EQ(ce.at<float>(70, 150), 1.f);
  // No samples: nothing is confident.
  EXPECT_EQ(cv::countNonZero(DepthConfidence(cv::Mat(40, 40, CV_32F, cv::Scalar(0)), 10, 0.1, 31)), 0);
  EXPECT_THROW(DepthConfidence(flat, 0, 0.1, 31), Error);
  EXPECT_THROW(DepthConfidence(flat, 10, 0.1, 30), Error);
}

TEST(DepthConfidence, EveryBackendReturnsItAndTheTrustedRegionHonoursTheThreshold) {
  const cv::Mat sparse = Grid(20, 2.f, 3.f);
  const cv::Mat rgb(sparse.size(), CV_8UC3, cv::Scalar(90, 90, 90));
  for (const std::string backend : {"nearest", "delaunay", "ipbasic", "bilateral"}) {
    SCOPED_TRACE(backend);
    DepthPredictorOptions o;
    o.backend = backend;
    o.confidence_distance_px = 8;
    const DensePrediction hull_only = DepthPredictor::Create(o)->Predict(rgb, sparse);
    ASSERT_EQ(hull_only.confidence.size(), sparse.size());
    ASSERT_EQ(hull_only.confidence.type(), CV_32FC1);
    // Zero outside the hull; inside it the predictor's own DepthConfidence.
    const cv::Mat expected = DepthConfidence(sparse, 8, o.confidence_spread, o.confidence_window_px);
    EXPECT_EQ(hull_only.confidence.at<float>(0, 0), 0.f);
    EXPECT_FLOAT_EQ(hull_only.confidence.at<float>(60, 60), expected.at<float>(60, 60));
    o.min_confidence = 0.5;
    const DensePrediction limited = DepthPredictor::Create(o)->Predict(rgb, sparse);
    const int hull = cv::countNonZero(hull_only.trusted), kept = cv::countNonZero(limited.trusted);
    EXPECT_LT(kept, hull * 3 / 4);  // the depth edge and the gaps between samples go
    EXPECT_GT(kept, hull / 10);
    for (int r = 0; r < sparse.rows; ++r)
      for (int c = 0; c < sparse.cols; ++c)
        if (limited.trusted.at<uint8_t>(r, c)) ASSERT_GE(limited.confidence.at<float>(r, c), 0.5f);
  }
  DepthPredictorOptions bad;
  bad.backend = "nearest";
  bad.min_confidence = 1.5;
  EXPECT_THROW(bad.Check(), Error);
}

TEST(AgreementConfidence, HalvesPerRelativeDifference) {
  const cv::Mat depth(2, 3, CV_32F, cv::Scalar(2.f));
  cv::Mat reference = depth.clone();
  reference.at<float>(0, 1) = 2.1f;  // 5 % off
  reference.at<float>(0, 2) = 1.8f;  // 10 % off, the other way
  cv::Mat with_hole = depth.clone();
  with_hole.at<float>(1, 0) = 0.f;
  const cv::Mat a = AgreementConfidence(with_hole, reference, 0.05);
  EXPECT_FLOAT_EQ(a.at<float>(0, 0), 1.f);
  EXPECT_NEAR(a.at<float>(0, 1), 0.5f, 1e-4f);
  EXPECT_NEAR(a.at<float>(0, 2), 0.25f, 1e-4f);
  EXPECT_EQ(a.at<float>(1, 0), 0.f);  // no depth, no confidence
  EXPECT_THROW(AgreementConfidence(depth, reference, 0), Error);
  EXPECT_THROW(AgreementConfidence(depth, cv::Mat(3, 2, CV_32F, cv::Scalar(1)), 0.05), Error);
}

TEST(AgreementConfidence, ThePredictorMultipliesItInAgainstASecondFill) {
  // Samples 2 m on the left, 3 m on the right: fills differ near the edge.
  const cv::Mat sparse = Grid(20, 2.f, 3.f);
  const cv::Mat rgb(sparse.size(), CV_8UC3, cv::Scalar(90, 90, 90));
  for (const std::string backend : {"nearest", "delaunay", "bilateral"}) {
    SCOPED_TRACE(backend);
    DepthPredictorOptions o;
    o.backend = backend;
    const DensePrediction plain = DepthPredictor::Create(o)->Predict(rgb, sparse);
    o.confidence_disagreement = 0.05;
    const DensePrediction both = DepthPredictor::Create(o)->Predict(rgb, sparse);
    // The delaunay backend is compared with the nearest-sample fill, the others with Delaunay.
    DepthPredictorOptions second;
    second.backend = backend == "delaunay" ? "nearest" : "delaunay";
    const cv::Mat reference = DepthPredictor::Create(second)->Predict(rgb, sparse).depth;
    const cv::Mat expected =
        plain.confidence.mul(AgreementConfidence(plain.depth, reference, 0.05));
    EXPECT_LT(cv::norm(both.confidence, expected, cv::NORM_INF), 1e-6);
    // The samples' confidence alone stays beside it (the TSDF's weight).
    EXPECT_EQ(cv::norm(both.sample_confidence, plain.confidence, cv::NORM_INF), 0);
    EXPECT_EQ(cv::norm(plain.sample_confidence, plain.confidence, cv::NORM_INF), 0);
    // Near the edge the fills disagree, so the confidence falls there.
    EXPECT_LT(cv::sum(both.confidence)[0], cv::sum(plain.confidence)[0]);
  }
  DepthPredictorOptions bad;
  bad.backend = "nearest";
  bad.confidence_disagreement = -1;
  EXPECT_THROW(bad.Check(), Error);
}

TEST(Sparsification, PerfectConfidenceMatchesTheOracleAndRandomOneIsFlat) {
  std::vector<std::pair<float, float>> perfect, random;
  uint32_t state = 12345;
  for (int i = 0; i < 10000; ++i) {
    const float error = 0.001f * (i % 1000);  // 0 .. 1 m
    perfect.emplace_back(1.f - error, error * error);
    state = state * 1664525u + 1013904223u;
    random.emplace_back(static_cast<float>(state >> 8), error * error);
  }
  const SparsificationCurve p = ComputeSparsification(perfect);
  ASSERT_EQ(p.rmse.size(), 20u);
  EXPECT_DOUBLE_EQ(p.fraction_kept.back(), 1.0);
  EXPECT_NEAR(p.ause, 0, 1e-9);
  EXPECT_LT(p.rmse[1], p.rmse[19] / 5);  // the most confident 10 % are the smallest errors
  // All pixels: the RMSE of uniform errors on [0, 1) is about 1 / sqrt(3).
  EXPECT_NEAR(p.rmse[19], 1 / std::sqrt(3.0), 0.01);
  const SparsificationCurve r = ComputeSparsification(random);
  EXPECT_NEAR(r.rmse[19], p.rmse[19], 1e-9);
  EXPECT_NEAR(r.rmse[3], r.rmse[19], 0.05);  // no information: flat
  EXPECT_GT(r.ause, 0.1);
}

}  // namespace
}  // namespace s2d
