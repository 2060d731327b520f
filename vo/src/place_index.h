#pragma once
// Internal: an appearance index over the keyframes' ORB descriptors, so that
// loop closing and relocalisation find a place the camera saw before without
// trusting the map's poses (which have drifted by then) and without matching
// every keyframe in full.
//
// It is a nearest-neighbour search by multi-index hashing, which needs no
// trained vocabulary: a 256-bit descriptor is cut into 16 chunks of 16 bits,
// and each (chunk position, value) lists the indexed descriptors that hold it.
// Two descriptors of one point, typically 20-40 bits apart, still share a
// chunk or two exactly, so the descriptors sharing a chunk with a query are
// the candidates; their Hamming distance decides. A keyframe's score is how
// many query descriptors have a close match among its descriptors.
#include <cstdint>
#include <opencv2/core.hpp>
#include <unordered_map>
#include <utility>
#include <vector>

namespace s2d::vo {

class PlaceIndex {
 public:
  // A match counts when its descriptors are at most this many bits apart.
  static constexpr int kMaxHamming = 50;

  // Indexes keyframe `id` (non-negative, new) by the rows of `descriptors`
  // (CV_8U, 32 bytes a row).
  void Add(int id, const cv::Mat& descriptors);
  // Keyframes with matches to the query's rows, most matches first, as (id,
  // matches); keep(id) false leaves a keyframe out. At most max_results.
  template <typename Keep>
  std::vector<std::pair<int, int>> Query(const cv::Mat& descriptors, int max_results,
                                         Keep keep) const;
  size_t keyframes() const { return keyframes_; }

 private:
  std::vector<std::pair<int, int>> Votes(const cv::Mat& descriptors) const;

  cv::Mat descriptors_;           // every indexed row
  std::vector<int> keyframe_of_;  // per row
  std::unordered_map<uint32_t, std::vector<int>> rows_of_word_;
  size_t keyframes_ = 0;
  int max_id_ = -1;
};

template <typename Keep>
std::vector<std::pair<int, int>> PlaceIndex::Query(const cv::Mat& descriptors, int max_results,
                                                   Keep keep) const {
  std::vector<std::pair<int, int>> out;
  for (const auto& v : Votes(descriptors)) {
    if (static_cast<int>(out.size()) >= max_results) break;
    if (keep(v.first)) out.push_back(v);
  }
  return out;
}

}  // namespace s2d::vo
