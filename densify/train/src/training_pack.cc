// `s2d train --pack`: the frames a training config draws from, in one file
// for scripts/train_gpu.py (format: docs/gpu_training.md). Frames are stored
// un-augmented at the network's resize height; the GPU script augments,
// samples and fills them itself, so a few hundred frames feed a long run.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <type_traits>
#include <vector>

#include "augmentation.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/progress.h"
#include "s2d/densify/model_file.h"
#include "s2d/densify/training.h"
#include "training_data.h"

namespace s2d {
namespace {

constexpr char kPackMagic[8] = {'S', '2', 'D', 'P', 'A', 'C', 'K', '\0'};
constexpr char kPackEnd[8] = {'S', '2', 'D', 'E', 'N', 'D', '\0', '\0'};
constexpr uint32_t kPackVersion = 2;

std::string FormatMegabytes(size_t bytes) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.1f MB", bytes / 1e6);
  return text;
}

// The config as "a.b: value" lines (nested structs dotted), for the script.
struct FlatWriter {
  std::ostringstream out;
  std::string prefix;
  template <class T>
  void operator()(const char* name, T& value) {
    if constexpr (std::is_same_v<T, std::string>) {
      out << prefix << name << ": " << value << "\n";
    } else if constexpr (std::is_same_v<T, bool>) {
      out << prefix << name << ": " << (value ? "true" : "false") << "\n";
    } else if constexpr (std::is_arithmetic_v<T>) {
      out.precision(17);
      out << prefix << name << ": " << value << "\n";
    } else if constexpr (std::is_same_v<T, std::vector<double>> ||
                         std::is_same_v<T, std::vector<int>>) {
      out.precision(17);
      out << prefix << name << ":";
      for (size_t i = 0; i < value.size(); ++i) out << (i ? ", " : " ") << value[i];
      out << "\n";
    } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
      out << prefix << name << ":";
      for (size_t i = 0; i < value.size(); ++i) out << (i ? ", " : " ") << value[i];
      out << "\n";
    } else {
      const std::string saved = prefix;
      prefix += std::string(name) + ".";
      value.VisitFields(*this);
      prefix = saved;
    }
  }
};

void PutU32(std::string& out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(char((v >> (8 * i)) & 0xFF));
}
void PutF32(std::string& out, float v) {
  uint32_t bits;
  std::memcpy(&bits, &v, 4);
  PutU32(out, bits);
}
void PutBytes(std::string& out, const std::vector<uchar>& bytes) {
  PutU32(out, uint32_t(bytes.size()));
  out.append(reinterpret_cast<const char*>(bytes.data()), bytes.size());
}

// Which frames go in: all of them, or max_frames distinct ones: first the
// frames with VO landmarks (few, and the only real samples), then the rest
// drawn as training draws them (train_weights respected).
std::vector<size_t> ChooseFrames(const train::FrameSource& source, const TrainConfig& config,
                                 int max_frames) {
  std::vector<size_t> frames;
  if (max_frames <= 0 || size_t(max_frames) >= source.size()) {
    for (size_t i = 0; i < source.size(); ++i) frames.push_back(i);
    return frames;
  }
  std::set<size_t> seen;
  if (config.landmark_samples_share > 0) {
    for (size_t i = 0; i < source.size() && frames.size() < size_t(max_frames); ++i)
      if (source.Landmarks(i) && seen.insert(i).second) frames.push_back(i);
  }
  const uint64_t seed = uint64_t(config.seed) ^ 0x9ACCull;
  for (uint64_t draw = 0; frames.size() < size_t(max_frames) && draw < 100ull * max_frames;
       ++draw) {
    const size_t f = source.Pick(train::MixSeed(seed, draw));
    if (seen.insert(f).second) frames.push_back(f);
  }
  return frames;
}

}  // namespace

PackReport WriteTrainingPack(const TrainConfig& config, const PackOptions& options) {
  config.Check();
  Require(options.jpeg_quality == 0 || (options.jpeg_quality >= 50 && options.jpeg_quality <= 100),
          "train --pack: jpeg quality must be 0 (lossless PNG) or in [50, 100], not " +
              std::to_string(options.jpeg_quality));
  const std::unique_ptr<train::FrameSource> source =
      train::MakeTrainSource(config, options.verbose);
  Require(source->size() > 0, "train --pack: the config's train_data has no frames");
  const std::vector<size_t> frames = ChooseFrames(*source, config, options.max_frames);

  FlatWriter settings;
  const_cast<TrainConfig&>(config).VisitFields(settings);
  settings.out << "pack.rgb_encoding: " << (options.jpeg_quality > 0 ? "jpeg" : "png") << "\n";
  settings.out << "pack.jpeg_quality: " << options.jpeg_quality << "\n";
  settings.out << "pack.sensor_effects_frozen: "
               << (config.sensor_effects.probability > 0 ? "true" : "false") << "\n";
  // Each frame names its part, so the script gives the packed frames of a
  // part that part's share of the draws, however many of them were packed.
  settings.out << "pack.part_shares: ";
  const std::vector<double> shares = source->PartShares();
  for (size_t k = 0; k < shares.size(); ++k) settings.out << (k ? "," : "") << shares[k];
  settings.out << "\n";

  std::string out(kPackMagic, 8);
  PutU32(out, kPackVersion);
  const std::string spec_text = ModelSpecToText(config.model);
  const std::string settings_text = settings.out.str();
  PutU32(out, uint32_t(spec_text.size()));
  out += spec_text;
  PutU32(out, uint32_t(settings_text.size()));
  out += settings_text;
  PutU32(out, uint32_t(frames.size()));

  PackReport report;
  const int resize_height = config.model.resize_height;
  std::optional<ProgressBar> progress;  // a line per tenth in a log, a bar on a terminal
  if (options.verbose) progress.emplace("pack (frames)", frames.size());
  for (size_t n = 0; n < frames.size(); ++n) {
    const size_t f = frames[n];
    cv::Mat rgb, depth;
    source->Get(f, &rgb, &depth);
    const bool sensor = source->IsSensorFrame(f);
    if (config.sensor_effects.probability > 0 && !sensor) {
      // Frozen into the frame once (training draws them anew for every draw).
      std::mt19937_64 rng(train::MixSeed(uint64_t(config.seed) ^ 0x5E50, f));
      rgb = rgb.clone();
      depth = depth.clone();
      train::ApplySensorEffects(config.sensor_effects, rng, &rgb, &depth);
    }
    const double base = double(resize_height) / rgb.rows;
    const cv::Size stored(std::max(1, int(std::lround(rgb.cols * base))), resize_height);
    cv::Mat small_rgb, small_depth;
    cv::resize(rgb, small_rgb, stored, 0, 0, base < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
    cv::resize(depth, small_depth, stored, 0, 0, cv::INTER_NEAREST);
    cv::Mat bgr, depth_mm;
    cv::cvtColor(small_rgb, bgr, cv::COLOR_RGB2BGR);
    // mm in 16 bits; beyond 65.5 m and non-finite values are holes.
    cv::Mat finite = small_depth == small_depth;
    small_depth.setTo(0, ~finite | (small_depth > 65.535f));
    small_depth.convertTo(depth_mm, CV_16U, 1000.0);
    std::vector<uchar> rgb_bytes, depth_bytes;
    if (options.jpeg_quality > 0) {
      cv::imencode(".jpg", bgr, rgb_bytes, {cv::IMWRITE_JPEG_QUALITY, options.jpeg_quality});
    } else {
      cv::imencode(".png", bgr, rgb_bytes, {cv::IMWRITE_PNG_COMPRESSION, 9});
    }
    // Level 9: about half OpenCV's default size on depth, at a few ms a frame.
    cv::imencode(".png", depth_mm, depth_bytes, {cv::IMWRITE_PNG_COMPRESSION, 9});
    out.push_back(sensor ? 1 : 0);
    PutU32(out, uint32_t(source->Part(f)));
    PutBytes(out, rgb_bytes);
    PutBytes(out, depth_bytes);

    // The VO's landmarks of this frame: pixels moved to the stored size, depth
    // in metres as WarpLandmarkSamples takes them per draw.
    std::vector<std::vector<float>> keyframes;
    if (const auto* sets = source->Landmarks(f)) {
      for (const train::LandmarkSamples& samples : *sets) {
        const std::optional<train::LandmarkSamples> metric =
            train::LandmarkSamplesInMetres(samples, depth, config.landmark_samples_max_depth_m,
                                           config.LandmarkSamplesTakeGroundTruthDepth());
        if (!metric) continue;
        std::vector<float> flat;
        for (const train::LandmarkSample& l : *metric) {
          flat.push_back(float((l.u + 0.5) * base - 0.5));
          flat.push_back(float((l.v + 0.5) * base - 0.5));
          flat.push_back(l.z);
        }
        keyframes.push_back(std::move(flat));
      }
    }
    PutU32(out, uint32_t(keyframes.size()));
    for (const std::vector<float>& flat : keyframes) {
      PutU32(out, uint32_t(flat.size() / 3));
      for (float v : flat) PutF32(out, v);
    }
    report.frames += 1;
    report.sensor_frames += sensor ? 1 : 0;
    report.landmark_sets += int(keyframes.size());
    if (progress) progress->Update(n + 1, FormatMegabytes(out.size()));
  }
  if (progress) progress->Finish(FormatMegabytes(out.size()));
  out.append(kPackEnd, 8);
  AtomicWrite(options.path, [&](const std::string& tmp) {
    std::ofstream file(tmp, std::ios::binary);
    file.write(out.data(), std::streamsize(out.size()));
    if (!file) throw Error(options.path + ": cannot write the pack");
  });
  report.bytes = out.size();
  return report;
}

}  // namespace s2d
