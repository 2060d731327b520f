#pragma once
// Training data (internal, torch-free): frame sources and an ordered,
// multi-threaded batch loader whose output depends only on the seed and the
// batch index, never on thread timing (so a resumed run sees the same data).
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "s2d/core/dataset.h"
#include "s2d/densify/training.h"

namespace s2d::train {

// A landmark a VO keyframe observed: its raw pixel and its depth along the
// keyframe's optical axis, in the VO's units.
struct LandmarkSample {
  float u = 0, v = 0, z = 0;
};
using LandmarkSamples = std::vector<LandmarkSample>;  // one keyframe's

// Full frames (any size) with ground-truth depth.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual size_t size() const = 0;
  // Thread-safe. rgb CV_8UC3 RGB, depth CV_32F metres.
  virtual void Get(size_t i, cv::Mat* rgb, cv::Mat* depth) const = 0;
  // The frame a training draw takes, from a uniform 64-bit random number:
  // uniform over the frames unless a mix weights its parts.
  virtual size_t Pick(uint64_t random) const { return random % size(); }
  // Frame i comes from a real sensor (a sequence folder), not a renderer.
  virtual bool IsSensorFrame(size_t /*i*/) const { return false; }
  // The VO keyframes of frame i (TrainConfig::landmark_samples), one per VO
  // run that made it a keyframe; null when it has none.
  virtual const std::vector<LandmarkSamples>* Landmarks(size_t /*i*/) const { return nullptr; }
  // The weighted parts Pick draws from (train_data entries): frame i's part,
  // and the share of draws each part gets (they sum to 1).
  virtual size_t Part(size_t /*i*/) const { return 0; }
  virtual std::vector<double> PartShares() const { return {1.0}; }
};

// Renders `views_per_scene` random views of each of `num_scenes` rooms (seeds
// seed, seed + 1, ...) with `num_threads` workers; frames kept in memory.
std::unique_ptr<FrameSource> MakeSyntheticPool(const SyntheticDataConfig& config,
                                               int num_threads, bool verbose);
// Random views of synthetic rooms, frame i of scene seed + i / views, deterministic.
// plain_wall_chance: SynthConfig's (0 = the rooms as textured as ever).
void RenderSyntheticViews(int scene_seed, int num_views, int width, int height,
                          double plain_wall_chance, int num_threads, std::vector<cv::Mat>* rgbs,
                          std::vector<cv::Mat>* depths);
// The train_data list of TrainConfig ("synthetic" and sequence folders), drawn
// from with train_weights.
std::unique_ptr<FrameSource> MakeTrainSource(const TrainConfig& config, bool verbose);
// A train_data / val_data entry with config.data_root applied: relative
// sequence folders are taken from it; "synthetic..." and absolute paths are kept.
std::string ResolveDataPath(const TrainConfig& config, const std::string& entry);
// Splits a comma-separated list, trimming blanks and dropping empty entries.
std::vector<std::string> SplitList(const std::string& s);
// How each train_data / val_data entry is opened (TrainConfig::register_depth
// and sequence_camera), by entry as written there; entries not named open with
// the defaults. Throws s2d::Error naming the field and the item for a
// malformed item or an entry that is neither.
std::map<std::string, SequenceOptions> SequenceOptionsByEntry(const TrainConfig& config);
// The options of `entry` in that map, the defaults where it is not named.
SequenceOptions OptionsOfEntry(const std::map<std::string, SequenceOptions>& options,
                               const std::string& entry);

// One network-ready sample: crop-size rgb (CV_8UC3), sparse and dense depth
// (CV_32F m). prefilled: the depth channel (net::PrefillDepth) when the
// loader computed it, so the training thread does not; else empty.
struct Sample {
  cv::Mat rgb, sparse, depth, prefilled;
};
// The RMSE (m) on the valid pixels of `depth` of the better of the first two
// channels of `prefilled` (the bilateral and Delaunay fills of a
// "bilateral+delaunay..." pre-fill): the baseline the loss rmse_vs_fill
// measures each image against. 0 where depth has no valid pixel.
double BetterFillRmse(const Sample& sample);

struct Batch {
  int64_t index = 0;  // global batch (iteration) index
  std::vector<Sample> samples;
};

// Deterministic sample: frame choice, augmentation and sparse sampling are all
// seeded from (seed, global sample index).
Sample MakeTrainSample(const FrameSource& source, const TrainConfig& config,
                       int64_t sample_index);
// Sets depth (CV_32F, 0 = hole) to 0 within margin_px of a depth edge (a
// jump of more than 10 % between neighbours) or of a hole: there an
// unregistered colour/depth pair puts the depth edge a few pixels off the
// colour edge, and the loss should not learn that offset.
void MaskNearDepthEdges(cv::Mat* depth, int margin_px);
// A keyframe's landmarks with their depth in metres: times the median ratio
// of ground-truth depth (`depth`, the source frame's, CV_32F) to landmark
// depth at their pixels, then those beyond max_depth_m dropped, as the app
// drops them (mapping.max_depth_m): nearly parallel rays put a few of a
// VO keyframe's landmarks kilometres away (kitchen_sequence with a keyframe
// every 1-2 frames: up to 14 600 x their keyframe's median depth), and
// one of them would swamp the net's mean-depth normalisation. None when
// fewer than 10 landmarks have ground truth under them. With
// ground_truth_depth each sample takes the depth under its pixel instead
// (TrainConfig::landmark_samples_depth), and those over holes are dropped.
std::optional<LandmarkSamples> LandmarkSamplesInMetres(const LandmarkSamples& samples,
                                                       const cv::Mat& depth, double max_depth_m,
                                                       bool ground_truth_depth = false);
// LandmarkSamplesInMetres moved with the augmentation into the crop (the 2x3
// source -> crop pixel map `transform`; depth divided by `scale`, as
// AugmentAndCrop does with depth). CV_32F crop-size sparse depth; empty when
// LandmarkSamplesInMetres has none.
cv::Mat WarpLandmarkSamples(const LandmarkSamples& samples, const cv::Mat& depth,
                            const cv::Matx23d& transform, cv::Size crop, double scale,
                            double max_depth_m, bool ground_truth_depth = false);
// Non-augmented sample (resize + centre crop, sampling seeded by `seed`).
Sample MakeEvalSample(const cv::Mat& rgb, const cv::Mat& depth, const ModelSpec& spec,
                      const SamplerOptions& sampler, uint64_t seed);

// Producer pool filling a bounded window of batches [next, next + capacity);
// Next() returns them strictly in index order.
class BatchLoader {
 public:
  BatchLoader(const FrameSource& source, const TrainConfig& config, int64_t first_batch,
              int num_threads, int capacity);
  ~BatchLoader();
  Batch Next();

 private:
  void Work();
  const FrameSource& source_;
  const TrainConfig& config_;
  int capacity_;
  std::mutex mutex_;
  std::condition_variable cv_produced_, cv_consumed_;
  std::map<int64_t, Batch> ready_;
  int64_t next_to_claim_;
  int64_t next_to_return_;
  bool stop_ = false;
  std::string error_;
  std::vector<std::thread> threads_;
};

// splitmix64: decorrelated seeds from (seed, index).
uint64_t MixSeed(uint64_t seed, uint64_t index);

}  // namespace s2d::train
