#include "training_data.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <random>

#include <opencv2/imgproc.hpp>

#include "augmentation.h"
#include "network.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/progress.h"
#include "s2d/core/synthetic.h"
#include "s2d/core/text.h"
#include "s2d/core/timing.h"
#include "s2d/vo/keyframes_file.h"

namespace s2d::train {

uint64_t MixSeed(uint64_t seed, uint64_t index) {
  uint64_t z = seed * 0x9E3779B97F4A7C15ull + index + 0x632BE59BD9B4E019ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

namespace {

class MemorySource : public FrameSource {
 public:
  size_t size() const override { return rgbs_.size(); }
  void Get(size_t i, cv::Mat* rgb, cv::Mat* depth) const override {
    *rgb = rgbs_.at(i);
    *depth = depths_.at(i);
  }
  std::vector<cv::Mat> rgbs_, depths_;
};

// Frames of RgbdSequences read lazily; one mutex per sequence because readers
// are not promised to be thread-safe.
class SequenceSource : public FrameSource {
 public:
  void Add(std::unique_ptr<RgbdSequence> sequence) {
    for (size_t i = 0; i < sequence->size(); ++i) index_.push_back({sequences_.size(), i});
    sequences_.push_back(std::move(sequence));
    mutexes_.push_back(std::make_unique<std::mutex>());
  }
  size_t size() const override { return index_.size(); }
  void Get(size_t i, cv::Mat* rgb, cv::Mat* depth) const override {
    const auto [s, f] = index_.at(i);
    RgbdFrame frame;
    {
      std::lock_guard<std::mutex> lock(*mutexes_[s]);
      frame = sequences_[s]->Frame(f);
    }
    if (frame.rgb.empty() || frame.depth.empty())
      throw Error(sequences_[s]->Name() + " frame " + std::to_string(f) +
                  ": training needs RGB and ground-truth depth");
    *rgb = frame.rgb;
    *depth = frame.depth;
  }
  bool IsSensorFrame(size_t) const override { return true; }
  const std::vector<LandmarkSamples>* Landmarks(size_t i) const override {
    auto it = landmarks_.find(i);
    return it == landmarks_.end() ? nullptr : &it->second;
  }
  size_t num_sequences() const { return sequences_.size(); }
  // The keyframes of `s2d vo <this one-sequence source> -o` (keyframes file `path`).
  void AttachKeyframes(const std::vector<Keyframe>& keyframes, const std::string& path) {
    for (const Keyframe& k : keyframes) {
      if (static_cast<size_t>(k.frame_index) >= index_.size())
        throw Error(path + ": keyframe at frame " + std::to_string(k.frame_index) +
                    ", but the training entry has " + std::to_string(index_.size()) +
                    " frames (was the VO run on this entry, with the same frame range?)");
      const Eigen::Isometry3d cam_from_world = k.world_from_cam.inverse();
      LandmarkSamples samples;
      for (const LandmarkObservation& o : k.landmarks) {
        const double z = (cam_from_world * o.point_in_world).z();
        if (z > 0)
          samples.push_back({static_cast<float>(o.pixel.x()), static_cast<float>(o.pixel.y()),
                             static_cast<float>(z)});
      }
      landmarks_[static_cast<size_t>(k.frame_index)].push_back(std::move(samples));
    }
  }

 private:
  std::map<size_t, std::vector<LandmarkSamples>> landmarks_;  // by frame
  std::vector<std::unique_ptr<RgbdSequence>> sequences_;
  std::vector<std::unique_ptr<std::mutex>> mutexes_;
  std::vector<std::pair<size_t, size_t>> index_;
};

// The parts of a training mix, each drawn with its weight (default: its
// frame count, i.e. uniform over all frames).
class ConcatSource : public FrameSource {
 public:
  void Add(std::unique_ptr<FrameSource> s, double weight) {
    offsets_.push_back(total_);
    total_ += s->size();
    sources_.push_back(std::move(s));
    weights_.push_back(weight);
  }
  size_t size() const override { return total_; }
  void Get(size_t i, cv::Mat* rgb, cv::Mat* depth) const override {
    const size_t k = Part(i);
    sources_[k]->Get(i - offsets_[k], rgb, depth);
  }
  bool IsSensorFrame(size_t i) const override {
    const size_t k = Part(i);
    return sources_[k]->IsSensorFrame(i - offsets_[k]);
  }
  const std::vector<LandmarkSamples>* Landmarks(size_t i) const override {
    const size_t k = Part(i);
    return sources_[k]->Landmarks(i - offsets_[k]);
  }
  size_t Part(size_t i) const override {
    size_t k = sources_.size() - 1;
    while (offsets_[k] > i) --k;
    return k;
  }
  std::vector<double> PartShares() const override {
    double sum = 0;
    for (double w : weights_) sum += w;
    std::vector<double> shares;
    for (double w : weights_) shares.push_back(w / sum);
    return shares;
  }
  size_t Pick(uint64_t random) const override {
    double sum = 0;
    for (double w : weights_) sum += w;
    // The top 53 bits choose the part; the rest, the frame within it.
    const double u = static_cast<double>(random >> 11) * 0x1.0p-53 * sum;
    size_t k = 0;
    for (double acc = weights_[0]; k + 1 < sources_.size() && u >= acc; acc += weights_[++k]) {
    }
    const uint64_t within = MixSeed(random, 1);
    return offsets_[k] + sources_[k]->Pick(within);
  }

 private:
  std::vector<std::unique_ptr<FrameSource>> sources_;
  std::vector<size_t> offsets_;
  std::vector<double> weights_;
  size_t total_ = 0;
};

}  // namespace

std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  for (const std::string& field : Split(s, ',')) {
    std::string item = Trim(field);
    if (!item.empty()) out.push_back(std::move(item));
  }
  return out;
}

std::string ResolveDataPath(const TrainConfig& config, const std::string& entry) {
  if (config.data_root.empty() || entry.rfind("synthetic", 0) == 0 || entry.empty() ||
      entry[0] == '/')
    return entry;
  return JoinPath(config.data_root, entry);
}

namespace {

// A sequence folder, or a folder of sequence folders (nyudepthv2/train/<scene>).
void AddSequences(const std::string& path, const SequenceOptions& options, SequenceSource* source,
                  bool verbose) {
  FrameRange range;
  bool has_range = false;
  if (!IsDirectory(SplitFrameRange(path, &range, &has_range)))
    throw Error(path + ": training data folder does not exist");
  try {
    DetectSequenceFormat(path);
  } catch (const Error&) {
    int added = 0;
    for (const std::string& name : ListDirectory(path)) {
      const std::string sub = JoinPath(path, name);
      if (!IsDirectory(sub)) continue;
      AddSequences(sub, options, source, false);
      ++added;
    }
    if (added == 0) throw;
    if (verbose) std::fprintf(stderr, "train data: %s: %d sequences\n", path.c_str(), added);
    return;
  }
  auto sequence = OpenSequence(path, options);
  if (!sequence->HasDepth())
    throw Error(path + ": this sequence has no ground-truth depth to train on");
  if (verbose)
    std::fprintf(stderr, "train data: %s (%s): %zu frames\n", path.c_str(),
                 sequence->Format().c_str(), sequence->size());
  source->Add(std::move(sequence));
}

// "<entry>=<text>; ..." of TrainConfig `field`, each text read by `parse`
// into the entry's options.
template <class Parse>
void ReadEntryOptions(const TrainConfig& config, const std::string& field, const std::string& text,
                      Parse parse, std::map<std::string, SequenceOptions>* options) {
  std::vector<std::string> entries = SplitList(config.train_data);
  if (!config.val_data.empty()) entries.push_back(Trim(config.val_data));
  for (const std::string& raw : Split(text, ';')) {
    const std::string item = Trim(raw);
    if (item.empty()) continue;
    const size_t eq = item.rfind('=');
    const std::string entry = eq == std::string::npos ? "" : Trim(item.substr(0, eq));
    const std::string numbers = eq == std::string::npos ? "" : Trim(item.substr(eq + 1));
    if (entry.empty() || numbers.empty())
      throw Error("train." + field + ": '" + item + "' is not '<train_data entry>=<numbers>'");
    if (std::find(entries.begin(), entries.end(), entry) == entries.end())
      throw Error("train." + field + ": '" + entry + "' is neither one of train_data's entries ('" +
                  config.train_data + "') nor val_data ('" + config.val_data + "')");
    if (entry.rfind("synthetic", 0) == 0)
      throw Error("train." + field + ": '" + entry + "' is rendered, not read from a sequence");
    parse(numbers, "train." + field + " (" + entry + ")", &(*options)[entry]);
  }
}

}  // namespace

std::map<std::string, SequenceOptions> SequenceOptionsByEntry(const TrainConfig& config) {
  std::map<std::string, SequenceOptions> options;
  ReadEntryOptions(
      config, "register_depth", config.register_depth,
      [](const std::string& text, const std::string& what, SequenceOptions* o) {
        o->depth_registration = ParseDepthRegistration(text, what);
      },
      &options);
  ReadEntryOptions(
      config, "sequence_camera", config.sequence_camera,
      [](const std::string& text, const std::string& what, SequenceOptions* o) {
        o->camera = ParseCamera(text, what);
      },
      &options);
  return options;
}

SequenceOptions OptionsOfEntry(const std::map<std::string, SequenceOptions>& options,
                               const std::string& entry) {
  const auto it = options.find(entry);
  return it == options.end() ? SequenceOptions{} : it->second;
}

void RenderSyntheticViews(int scene_seed, int num_views, int width, int height,
                          double plain_wall_chance, int num_threads, std::vector<cv::Mat>* rgbs,
                          std::vector<cv::Mat>* depths) {
  SynthConfig synth;
  synth.seed = scene_seed;
  synth.width = width;
  synth.height = height;
  synth.plain_wall_chance = plain_wall_chance;
  // A long hand-held path; the views are spread along it (about 1 s apart) so
  // they look at different parts of the room.
  synth.num_frames = std::max(30, num_views * 30);
  synth.num_threads = num_threads;
  const SyntheticScene scene = SyntheticScene::Generate(synth, scene_seed);
  const Trajectory trajectory = scene.MakeTrajectory(synth);
  const PinholeCamera camera = synth.Camera();
  std::mt19937_64 rng(MixSeed(static_cast<uint64_t>(scene_seed), 77));
  const size_t stride = trajectory.size() / num_views;
  for (int v = 0; v < num_views; ++v) {
    const size_t i = std::min(trajectory.size() - 1, v * stride + rng() % std::max<size_t>(1, stride));
    RgbdFrame frame = scene.Render(camera, trajectory[i].world_from_cam, num_threads);
    rgbs->push_back(frame.rgb);
    depths->push_back(frame.depth);
  }
}

std::unique_ptr<FrameSource> MakeSyntheticPool(const SyntheticDataConfig& config,
                                               int num_threads, bool verbose) {
  auto pool = std::make_unique<MemorySource>();
  std::optional<ProgressBar> progress;  // a line per tenth in a log, a bar on a terminal
  if (verbose) progress.emplace("synthetic pool (scenes)", config.num_scenes);
  for (int k = 0; k < config.num_scenes; ++k) {
    RenderSyntheticViews(config.seed + k, config.views_per_scene, config.render_width,
                         config.render_height, config.plain_wall_chance, num_threads, &pool->rgbs_,
                         &pool->depths_);
    if (progress) progress->Update(k + 1, std::to_string(pool->rgbs_.size()) + " frames");
  }
  if (progress) progress->Finish(std::to_string(pool->rgbs_.size()) + " frames");
  return pool;
}

std::unique_ptr<FrameSource> MakeTrainSource(const TrainConfig& config, bool verbose) {
  const std::vector<std::string> entries = SplitList(config.train_data);
  std::vector<double> weights;
  for (const std::string& w : SplitList(config.train_weights)) {
    char* end = nullptr;
    const double v = std::strtod(w.c_str(), &end);
    if (*end != 0 || !(v >= 0) || !std::isfinite(v))
      throw Error("train.train_weights = '" + config.train_weights + "': '" + w +
                  "' is not a weight >= 0");
    weights.push_back(v);
  }
  if (!weights.empty() && weights.size() != entries.size())
    throw Error("train.train_weights = '" + config.train_weights + "' has " +
                std::to_string(weights.size()) + " weights for " +
                std::to_string(entries.size()) + " train_data entries");
  // landmark_samples: "<train_data entry>=<keyframes file>, ...".
  std::vector<std::pair<std::string, std::string>> landmark_files;
  for (const std::string& item : SplitList(config.landmark_samples)) {
    const size_t eq = item.rfind('=');
    const std::string entry = eq == std::string::npos ? "" : Trim(item.substr(0, eq));
    const std::string path = eq == std::string::npos ? "" : Trim(item.substr(eq + 1));
    if (entry.empty() || path.empty())
      throw Error("train.landmark_samples: '" + item +
                  "' is not '<train_data entry>=<keyframes.txt of s2d vo>'");
    if (std::find(entries.begin(), entries.end(), entry) == entries.end())
      throw Error("train.landmark_samples: '" + entry + "' is not one of train_data's entries ('" +
                  config.train_data + "')");
    landmark_files.push_back({entry, path});
  }
  const std::map<std::string, SequenceOptions> options = SequenceOptionsByEntry(config);
  auto all = std::make_unique<ConcatSource>();
  for (size_t e = 0; e < entries.size(); ++e) {
    std::unique_ptr<FrameSource> part;
    if (entries[e] == "synthetic") {
      part = MakeSyntheticPool(config.synthetic, config.num_threads, verbose);
    } else {
      auto sequences = std::make_unique<SequenceSource>();
      AddSequences(ResolveDataPath(config, entries[e]), OptionsOfEntry(options, entries[e]),
                   sequences.get(), verbose);
      for (const auto& [entry, path] : landmark_files) {
        if (entry != entries[e]) continue;
        if (sequences->num_sequences() != 1)
          throw Error("train.landmark_samples: '" + entry + "' holds " +
                      std::to_string(sequences->num_sequences()) +
                      " sequences; VO keyframes belong to one");
        const std::vector<Keyframe> keyframes = ReadKeyframesFile(path);
        sequences->AttachKeyframes(keyframes, path);
        if (verbose)
          std::fprintf(stderr, "train data: %s: %zu VO keyframes from %s\n", entry.c_str(),
                       keyframes.size(), path.c_str());
      }
      part = std::move(sequences);
    }
    const double weight = weights.empty() ? static_cast<double>(part->size()) : weights[e];
    if (part->size() > 0 && weight > 0) all->Add(std::move(part), weight);
  }
  if (all->size() == 0) throw Error("train.train_data = '" + config.train_data + "': no frames");
  return all;
}

Sample MakeTrainSample(const FrameSource& source, const TrainConfig& config,
                       int64_t sample_index) {
  std::mt19937_64 rng(MixSeed(static_cast<uint64_t>(config.seed), sample_index));
  const size_t frame = source.Pick(rng());
  cv::Mat rgb, depth;
  source.Get(frame, &rgb, &depth);
  if (config.sensor_effects.probability > 0 && !source.IsSensorFrame(frame)) {
    // A stream of its own: with the effects off, the draws below are unchanged.
    std::mt19937_64 sensor_rng(MixSeed(static_cast<uint64_t>(config.seed) ^ 0x5E50, sample_index));
    rgb = rgb.clone();  // the source keeps its frames
    depth = depth.clone();
    ApplySensorEffects(config.sensor_effects, sensor_rng, &rgb, &depth);
  }
  const AugmentParams params = DrawAugmentParams(config.augment, rng);
  const ModelSpec& spec = config.model;
  Sample s;
  AugmentAndCrop(rgb, depth, params, spec.resize_height,
                 cv::Size(spec.input_width, spec.input_height), &s.rgb, &s.depth);
  if (spec.UsesDepth()) {
    // A frame the VO made a keyframe may take that keyframe's landmarks.
    const std::vector<LandmarkSamples>* keyframes =
        config.landmark_samples_share > 0 ? source.Landmarks(frame) : nullptr;
    if (keyframes &&
        std::uniform_real_distribution<double>(0, 1)(rng) < config.landmark_samples_share) {
      const LandmarkSamples& samples = (*keyframes)[rng() % keyframes->size()];
      const cv::Size crop(spec.input_width, spec.input_height);
      s.sparse = WarpLandmarkSamples(samples, depth,
                                     AugmentTransform(rgb.size(), params, spec.resize_height, crop),
                                     crop, params.scale, config.landmark_samples_max_depth_m,
                                     config.LandmarkSamplesTakeGroundTruthDepth());
    }
    if (s.sparse.empty()) s.sparse = SampleSparseDepth(s.depth, s.rgb, config.sampler, rng());
  } else {
    s.sparse = cv::Mat::zeros(s.depth.size(), CV_32F);
  }
  // After sampling: the sensor measured these samples; only the loss skips the band.
  if (config.sensor_edge_margin_px > 0 && source.IsSensorFrame(frame))
    MaskNearDepthEdges(&s.depth, config.sensor_edge_margin_px);
  return s;
}

std::optional<LandmarkSamples> LandmarkSamplesInMetres(const LandmarkSamples& samples,
                                                       const cv::Mat& depth, double max_depth_m,
                                                       bool ground_truth_depth) {
  constexpr size_t kMinWithGroundTruth = 10;
  // The ground truth under a landmark's pixel; 0 off the image or over a hole.
  const auto depth_under = [&depth](const LandmarkSample& l) {
    const int x = static_cast<int>(std::lround(l.u)), y = static_cast<int>(std::lround(l.v));
    return x >= 0 && y >= 0 && x < depth.cols && y < depth.rows ? depth.at<float>(y, x) : 0.0f;
  };
  std::vector<double> ratios;  // ground truth / landmark depth
  for (const LandmarkSample& l : samples)
    if (const float g = depth_under(l); g > 0) ratios.push_back(g / l.z);
  if (ratios.size() < kMinWithGroundTruth) return std::nullopt;
  const double to_metres = Median(std::move(ratios));
  LandmarkSamples metric;
  for (const LandmarkSample& l : samples) {
    const double z = ground_truth_depth ? depth_under(l) : l.z * to_metres;
    if (z <= 0) continue;  // a hole: no depth to give this pixel
    if (z <= max_depth_m) metric.push_back({l.u, l.v, static_cast<float>(z)});
  }
  return metric;
}

cv::Mat WarpLandmarkSamples(const LandmarkSamples& samples, const cv::Mat& depth,
                            const cv::Matx23d& transform, cv::Size crop, double scale,
                            double max_depth_m, bool ground_truth_depth) {
  const std::optional<LandmarkSamples> metric =
      LandmarkSamplesInMetres(samples, depth, max_depth_m, ground_truth_depth);
  if (!metric) return cv::Mat();
  cv::Mat sparse(crop, CV_32F, cv::Scalar(0));
  for (const LandmarkSample& l : *metric) {
    const cv::Vec3d p(l.u, l.v, 1.0);
    const int x = static_cast<int>(std::lround(transform.row(0).dot(p.t())));
    const int y = static_cast<int>(std::lround(transform.row(1).dot(p.t())));
    if (x < 0 || y < 0 || x >= crop.width || y >= crop.height) continue;
    const float z = static_cast<float>(l.z / scale);
    float& out = sparse.at<float>(y, x);
    if (out == 0 || z < out) out = z;  // two on one pixel: the nearer occludes
  }
  return sparse;
}

double BetterFillRmse(const Sample& sample) {
  Require(sample.prefilled.channels() >= 2 && sample.prefilled.size() == sample.depth.size(),
          "training sample: rmse_vs_fill needs the bilateral and Delaunay fills of the crop");
  const int k = sample.prefilled.channels();
  double sum[2] = {0, 0};
  int64_t count = 0;
  for (int y = 0; y < sample.depth.rows; ++y) {
    const float* d = sample.depth.ptr<float>(y);
    const float* f = sample.prefilled.ptr<float>(y);
    for (int x = 0; x < sample.depth.cols; ++x) {
      if (!(d[x] > 0)) continue;
      ++count;
      for (int c = 0; c < 2; ++c) sum[c] += double(f[k * x + c] - d[x]) * (f[k * x + c] - d[x]);
    }
  }
  return count == 0 ? 0 : std::sqrt(std::min(sum[0], sum[1]) / count);
}

void MaskNearDepthEdges(cv::Mat* depth, int margin_px) {
  CV_Assert(depth->type() == CV_32F);
  const cv::Mat holes = *depth <= 0;
  cv::Mat lowest = depth->clone();  // 3x3 minimum; holes do not lower it
  lowest.setTo(std::numeric_limits<float>::max(), holes);
  cv::erode(lowest, lowest, cv::Mat());
  cv::Mat highest;  // 3x3 maximum
  cv::dilate(*depth, highest, cv::Mat());
  cv::Mat band = (highest > 1.1f * lowest) & ~holes;
  cv::Mat hole_border;
  cv::dilate(holes, hole_border, cv::Mat());
  band |= hole_border & ~holes;
  const int k = 2 * margin_px + 1;
  cv::dilate(band, band, cv::getStructuringElement(cv::MORPH_RECT, {k, k}));
  depth->setTo(0, band);
}

Sample MakeEvalSample(const cv::Mat& rgb, const cv::Mat& depth, const ModelSpec& spec,
                      const SamplerOptions& sampler, uint64_t seed) {
  Sample s;
  AugmentAndCrop(rgb, depth, AugmentParams(), spec.resize_height,
                 cv::Size(spec.input_width, spec.input_height), &s.rgb, &s.depth);
  if (sampler.num_samples > 0) {
    s.sparse = SampleSparseDepth(s.depth, s.rgb, sampler, seed);
  } else {
    s.sparse = cv::Mat::zeros(s.depth.size(), CV_32F);
  }
  return s;
}

BatchLoader::BatchLoader(const FrameSource& source, const TrainConfig& config,
                         int64_t first_batch, int num_threads, int capacity)
    : source_(source),
      config_(config),
      capacity_(std::max(1, capacity)),
      next_to_claim_(first_batch),
      next_to_return_(first_batch) {
  for (int t = 0; t < std::max(1, num_threads); ++t) threads_.emplace_back([this] { Work(); });
}

BatchLoader::~BatchLoader() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_consumed_.notify_all();
  for (auto& t : threads_) t.join();
}

void BatchLoader::Work() {
  while (true) {
    int64_t index;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_consumed_.wait(lock, [&] {
        return stop_ || next_to_claim_ < next_to_return_ + capacity_;
      });
      if (stop_) return;
      index = next_to_claim_++;
    }
    Batch batch;
    batch.index = index;
    try {
      for (int b = 0; b < config_.batch_size; ++b) {
        Sample s = MakeTrainSample(source_, config_, index * config_.batch_size + b);
        if (config_.model.UsesDepth()) s.prefilled = net::PrefillDepth(config_.model, s.rgb, s.sparse);
        batch.samples.push_back(std::move(s));
      }
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = e.what();
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ready_[index] = std::move(batch);
    }
    cv_produced_.notify_all();
  }
}

Batch BatchLoader::Next() {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_produced_.wait(lock, [&] { return !error_.empty() || ready_.count(next_to_return_); });
  if (!error_.empty()) throw Error("training data: " + error_);
  Batch batch = std::move(ready_[next_to_return_]);
  ready_.erase(next_to_return_);
  ++next_to_return_;
  lock.unlock();
  cv_consumed_.notify_all();
  return batch;
}

}  // namespace s2d::train
