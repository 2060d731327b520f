#include "place_index.h"

#include <algorithm>
#include <opencv2/core/hal/hal.hpp>

#include "s2d/core/error.h"

namespace s2d::vo {
namespace {

constexpr int kChunks = 16;  // 16-bit chunks of a 256-bit descriptor
// A chunk value this many rows share is a pattern ORB descriptors have in
// common, not a trait of one point: looking through it costs without telling.
constexpr size_t kMaxRowsPerWord = 2000;

uint32_t Word(const uchar* d, uint32_t chunk) {
  return chunk << 16 | uint32_t{d[2 * chunk]} << 8 | d[2 * chunk + 1];
}

void RequireDescriptors(const cv::Mat& d) {
  Require(d.empty() || (d.type() == CV_8U && d.cols == 32),
          "PlaceIndex: descriptors must be 32-byte CV_8U rows");
}

}  // namespace

void PlaceIndex::Add(int id, const cv::Mat& descriptors) {
  RequireDescriptors(descriptors);
  Require(id > max_id_, "PlaceIndex: keyframe ids must be new and increasing");
  max_id_ = id;
  ++keyframes_;
  if (descriptors.empty()) return;
  const int first = descriptors_.rows;
  descriptors_.push_back(descriptors);
  keyframe_of_.resize(descriptors_.rows, id);
  for (int r = 0; r < descriptors.rows; ++r) {
    const uchar* d = descriptors.ptr<uchar>(r);
    for (uint32_t c = 0; c < kChunks; ++c) rows_of_word_[Word(d, c)].push_back(first + r);
  }
}

std::vector<std::pair<int, int>> PlaceIndex::Votes(const cv::Mat& descriptors) const {
  RequireDescriptors(descriptors);
  if (descriptors.empty() || descriptors_.empty()) return {};
  std::vector<int> seen_by(descriptors_.rows, -1);  // query row that last looked at a row
  std::vector<int> counted_for(max_id_ + 1, -1);    // query row that last voted for a keyframe
  std::vector<int> votes(max_id_ + 1, 0);
  for (int q = 0; q < descriptors.rows; ++q) {
    const uchar* d = descriptors.ptr<uchar>(q);
    for (uint32_t c = 0; c < kChunks; ++c) {
      auto it = rows_of_word_.find(Word(d, c));
      if (it == rows_of_word_.end() || it->second.size() > kMaxRowsPerWord) continue;
      for (int row : it->second) {
        if (seen_by[row] == q) continue;
        seen_by[row] = q;
        const int kf = keyframe_of_[row];
        if (counted_for[kf] == q) continue;
        if (cv::hal::normHamming(d, descriptors_.ptr<uchar>(row), 32) > kMaxHamming) continue;
        counted_for[kf] = q;
        ++votes[kf];
      }
    }
  }
  std::vector<std::pair<int, int>> out;
  for (int kf = 0; kf <= max_id_; ++kf)
    if (votes[kf] > 0) out.push_back({kf, votes[kf]});
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) {
    return a.second != b.second ? a.second > b.second : a.first > b.first;
  });
  return out;
}

}  // namespace s2d::vo
