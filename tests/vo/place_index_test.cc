// PlaceIndex finds keyframes by appearance: a noisy copy of one keyframe's
// descriptors, and, on real footage, the place kitchen_sequence comes back to.
#include "place_index.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <random>

#include "orb_features.h"
#include "s2d/core/error.h"
#include "s2d/core/image_io.h"
#include "testing/testing.h"

namespace s2d::vo {
namespace {

cv::Mat RandomDescriptors(int rows, std::mt19937* rng) {
  cv::Mat d(rows, 32, CV_8U);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < 32; ++c) d.at<uchar>(r, c) = static_cast<uchar>(byte(*rng));
  return d;
}

// Flips `bits` distinct random bits of every row.
cv::Mat WithFlippedBits(const cv::Mat& d, int bits, std::mt19937* rng) {
  cv::Mat out = d.clone();
  std::vector<int> order(256);
  for (int i = 0; i < 256; ++i) order[i] = i;
  for (int r = 0; r < out.rows; ++r) {
    std::shuffle(order.begin(), order.end(), *rng);
    for (int b = 0; b < bits; ++b)
      out.at<uchar>(r, order[b] / 8) ^= static_cast<uchar>(1 << (order[b] % 8));
  }
  return out;
}

TEST(PlaceIndex, FindsTheKeyframeANoisyCopyComesFrom) {
  std::mt19937 rng(3);
  PlaceIndex index;
  std::vector<cv::Mat> keyframes;
  for (int k = 0; k < 40; ++k) {
    keyframes.push_back(RandomDescriptors(500, &rng));
    index.Add(k, keyframes.back());
  }
  EXPECT_EQ(index.keyframes(), 40u);
  // 30 of 256 bits changed: another view of the same points.
  const cv::Mat query = WithFlippedBits(keyframes[17], 30, &rng);
  const auto all = [](int) { return true; };
  const auto best = index.Query(query, 3, all);
  ASSERT_FALSE(best.empty());
  EXPECT_EQ(best[0].first, 17);
  EXPECT_GT(best[0].second, 400);  // of 500: each shares a 16-bit chunk with its original
  if (best.size() > 1) EXPECT_LT(best[1].second, 5);
  // keep() leaves keyframe 17 out; an unrelated query matches nothing.
  const auto without = index.Query(query, 3, [](int id) { return id != 17; });
  for (const auto& [id, votes] : without) EXPECT_LT(votes, 5);
  const auto unrelated = index.Query(RandomDescriptors(500, &rng), 3, all);
  for (const auto& [id, votes] : unrelated) EXPECT_LT(votes, 5);
  EXPECT_THROW(index.Add(17, keyframes[0]), Error);  // ids must be new
}

TEST(PlaceIndex, FindsWhereTheKitchenWalkComesBack) {
  // kitchen_sequence ends where it began: frames 450-499 look at what frames
  // 20-60 saw, from 0.4 m and 25 degrees away (ground-truth poses). Indexed:
  // every 20th frame up to 400.
  const PinholeCamera camera(585, 585, 320, 240, 640, 480);
  VoConfig config;
  FeatureExtractor extractor(camera, config);
  const auto features = [&](int frame) {
    char name[64];
    std::snprintf(name, sizeof(name), "kitchen_sequence/frame-%06d.color.jpg", frame);
    cv::Mat gray;
    cv::cvtColor(ReadRgb(testing::SharedData(name)), gray, cv::COLOR_RGB2GRAY);
    return extractor.Extract(gray).descriptors;
  };
  PlaceIndex index;
  for (int frame = 0; frame <= 400; frame += 20) index.Add(frame, features(frame));
  for (int frame : {450, 470, 490}) {
    // As loop closing asks: the recent keyframes (here 360-400, seen
    // moments ago) are left out.
    const auto best = index.Query(features(frame), 1, [](int id) { return id <= 340; });
    ASSERT_EQ(best.size(), 1u) << frame;
    EXPECT_GE(best[0].first, 20) << frame;
    EXPECT_LE(best[0].first, 60) << frame;
  }
}

}  // namespace
}  // namespace s2d::vo
