// FeatureExtractor builds ORB itself (one pyramid, angles and descriptors only
// for the kept keypoints): its keypoints and descriptors must be cv::ORB's, to
// the bit, on real frames and for other pyramid settings.
#include "orb_features.h"

#include <gtest/gtest.h>

#include <map>
#include <opencv2/imgproc.hpp>
#include <tuple>

#include "s2d/core/image_io.h"
#include "testing/testing.h"

namespace s2d::vo {
namespace {

cv::Mat Gray(const std::string& relative, double resize = 1.0) {
  const cv::Mat rgb = ReadRgb(testing::SharedData(relative));
  cv::Mat gray;
  cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);
  if (resize != 1.0) cv::resize(gray, gray, cv::Size(), resize, resize, cv::INTER_AREA);
  return gray;
}

// Compares the extractor with cv::ORB configured as it used to be called.
void ExpectSameAsOpenCvOrb(const cv::Mat& gray, const VoConfig& config) {
  const PinholeCamera camera(500, 500, gray.cols / 2.0, gray.rows / 2.0, gray.cols, gray.rows);
  FeatureExtractor extractor(camera, config);
  const Features f = extractor.Extract(gray);
  ASSERT_GT(f.size(), 100u);
  ASSERT_EQ(f.descriptors.rows, static_cast<int>(f.size()));

  // Every keypoint is one of cv::ORB's corners (first threshold, or the retry's), same angle.
  const auto detect = [&](int threshold) {
    std::vector<cv::KeyPoint> k;
    cv::ORB::create(2 * config.num_features, static_cast<float>(config.orb_scale_factor),
                    config.orb_levels, 31, 0, 2, cv::ORB::FAST_SCORE, 31, threshold)
        ->detect(gray, k);
    return k;
  };
  std::vector<cv::KeyPoint> reference = detect(config.orb_fast_threshold);
  if (static_cast<int>(reference.size()) < config.num_features) {
    reference = detect(config.orb_min_fast_threshold);
  }
  std::map<std::tuple<float, float, int>, cv::KeyPoint> by_position;
  for (const cv::KeyPoint& k : reference) by_position[{k.pt.x, k.pt.y, k.octave}] = k;
  for (const cv::KeyPoint& k : f.keypoints) {
    const auto it = by_position.find({k.pt.x, k.pt.y, k.octave});
    ASSERT_NE(it, by_position.end()) << "keypoint not found by cv::ORB at " << k.pt;
    EXPECT_EQ(it->second.angle, k.angle);
    EXPECT_EQ(it->second.response, k.response);
    EXPECT_EQ(it->second.size, k.size);
  }

  // Descriptors as cv::ORB::compute gives them for these keypoints, in its order.
  std::vector<cv::KeyPoint> kps = f.keypoints;
  cv::Mat descriptors;
  cv::ORB::create(2 * config.num_features, static_cast<float>(config.orb_scale_factor),
                  config.orb_levels)
      ->compute(gray, kps, descriptors);
  ASSERT_EQ(kps.size(), f.size());
  for (size_t i = 0; i < kps.size(); ++i) ASSERT_EQ(kps[i].pt, f.keypoints[i].pt) << i;
  EXPECT_EQ(cv::norm(descriptors, f.descriptors, cv::NORM_HAMMING), 0);
}

TEST(FeatureExtractor, MatchesOpenCvOrbOnRealFrames) {
  VoConfig config;
  ExpectSameAsOpenCvOrb(Gray("box_sequence/frame-000015.color.png"), config);
  ExpectSameAsOpenCvOrb(Gray("box_sequence/frame-000055.color.png"), config);
}

TEST(FeatureExtractor, MatchesOpenCvOrbForOtherPyramidsAndTheRetry) {
  VoConfig config;
  config.orb_levels = 8;
  config.orb_scale_factor = 1.3;
  config.num_features = 600;
  ExpectSameAsOpenCvOrb(Gray("box_sequence/frame-000015.color.png"), config);
  // A high first threshold finds fewer corners than num_features: the retry runs.
  VoConfig retry;
  retry.orb_fast_threshold = 60;
  retry.orb_min_fast_threshold = 15;
  const cv::Mat gray = Gray("box_sequence/frame-000015.color.png");
  std::vector<cv::KeyPoint> k;
  cv::ORB::create(2 * retry.num_features, 1.2f, retry.orb_levels, 31, 0, 2, cv::ORB::FAST_SCORE, 31,
                  retry.orb_fast_threshold)
      ->detect(gray, k);
  ASSERT_LT(static_cast<int>(k.size()), retry.num_features);
  ExpectSameAsOpenCvOrb(gray, retry);
  // 320x240 with the defaults.
  ExpectSameAsOpenCvOrb(Gray("box_sequence/frame-000055.color.png", 0.5), VoConfig{});
}

TEST(FeatureExtractor, BlankImageGivesNoFeatures) {
  VoConfig config;
  const cv::Mat blank(480, 640, CV_8U, cv::Scalar(128));
  const PinholeCamera camera(500, 500, 320, 240, 640, 480);
  FeatureExtractor extractor(camera, config);
  const Features f = extractor.Extract(blank);
  EXPECT_EQ(f.size(), 0u);
  EXPECT_TRUE(f.descriptors.empty());
}

}  // namespace
}  // namespace s2d::vo
