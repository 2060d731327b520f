// `s2d info <path>`: detect a dataset's layout and summarise it (format, frames,
// resolution, depth range over sampled frames, intrinsics and their source,
// ground-truth poses); for a model file (*.s2dm) print what it carries.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "commands.h"
#include "s2d/core/dataset.h"
#include "s2d/core/error.h"
#include "s2d/core/limits.h"
#include "s2d/core/text.h"
#include "s2d/densify/model_file.h"
#include "yaml_config.h"

namespace s2d::app {

Eigen::Vector3d ParseCameraOffset(const std::string& text) {
  const std::vector<double> v = ParseNumbers(text, "--gt-camera-offset");
  if (v.size() != 3 || !std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]))
    throw Error("--gt-camera-offset '" + text +
                "': expected three finite numbers x,y,z in metres, e.g. 0.025,0,0");
  return {v[0], v[1], v[2]};
}

SequenceOptions ParseSequenceOptions(const std::string& format, const std::string& camera,
                                     const std::string& register_depth) {
  SequenceOptions options;
  options.format = format;
  if (!camera.empty()) options.camera = ParseCamera(camera);
  if (!register_depth.empty()) options.depth_registration = ParseDepthRegistration(register_depth);
  return options;
}

namespace {

struct Range {
  size_t valid = 0, total = 0;
  std::vector<float> values;  // subsampled, for the median
  float min = 0, max = 0;
  void Add(const cv::Mat& depth) {
    if (depth.empty()) return;
    total += depth.total();
    for (int r = 0; r < depth.rows; ++r) {
      const float* p = depth.ptr<float>(r);
      for (int c = 0; c < depth.cols; ++c) {
        if (!(p[c] > 0)) continue;
        if (valid == 0 || p[c] < min) min = p[c];
        if (valid == 0 || p[c] > max) max = p[c];
        if (valid % 7 == 0) values.push_back(p[c]);
        ++valid;
      }
    }
  }
  std::string ToString() const {
    if (total == 0) return "none";
    char buf[256];
    if (valid == 0) return "no valid pixels";
    std::vector<float> v = values;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    std::snprintf(buf, sizeof(buf), "%.3f .. %.3f m (median %.3f m), %.1f %% of pixels valid", min,
                  max, v[v.size() / 2], 100.0 * valid / total);
    return buf;
  }
};

void PrintInfo(const std::string& path, const SequenceOptions& options, int max_samples) {
  const std::unique_ptr<RgbdSequence> seq = OpenSequence(path, options);
  std::vector<size_t> samples;
  const size_t n = seq->size();
  const size_t k = std::min<size_t>(n, static_cast<size_t>(std::max(1, max_samples)));
  for (size_t i = 0; i < k; ++i) samples.push_back(k == 1 ? 0 : i * (n - 1) / (k - 1));
  Range dense, sparse;
  std::set<std::pair<int, int>> sizes;
  size_t with_pose = 0;
  double t0 = 0, t1 = 0;
  for (size_t j = 0; j < samples.size(); ++j) {
    const RgbdFrame f = seq->Frame(samples[j]);
    sizes.insert({f.rgb.cols, f.rgb.rows});
    dense.Add(f.depth);
    sparse.Add(f.sparse_depth);
    with_pose += f.world_from_cam.has_value();
    if (j == 0) t0 = f.timestamp;
    t1 = f.timestamp;
  }
  std::string resolution;
  for (const auto& [w, h] : sizes) {
    resolution += (resolution.empty() ? "" : ", ") + std::to_string(w) + "x" + std::to_string(h);
  }
  const PinholeCamera cam = seq->Camera();
  std::printf("path:          %s\n", path.c_str());
  std::printf("format:        %s\n", seq->Format().c_str());
  std::printf("name:          %s\n", seq->Name().c_str());
  std::printf("frames:        %zu\n", n);
  std::printf("resolution:    %s%s\n", resolution.c_str(),
              sizes.size() > 1 ? " (varies per frame)" : "");
  std::printf("time span:     %.3f .. %.3f s (sampled frames)\n", t0, t1);
  std::printf("intrinsics:    %s\n", cam.ToString().c_str());
  std::printf("  source:      %s\n", seq->CameraSource().c_str());
  std::printf("depth:         %s\n",
              seq->HasDepth() ? dense.ToString().c_str() : "none (no dense depth)");
  if (sparse.total > 0) {
    std::printf("sparse depth:  %s, %.0f points per frame\n", sparse.ToString().c_str(),
                static_cast<double>(sparse.valid) / samples.size());
  }
  std::printf("ground truth:  %s\n",
              seq->HasGroundTruthPoses()
                  ? ("poses (world_from_cam), " + std::to_string(with_pose) + " of " +
                     std::to_string(samples.size()) + " sampled frames posed")
                        .c_str()
                  : "no poses");
  std::printf("sampled:       %zu of %zu frames\n", samples.size(), n);
}

// Architecture, preprocessing, size and provenance notes of a model file.
void PrintModelInfo(const std::string& path) {
  const ModelFile file = ReadModelFile(path);  // names the file and the problem
  size_t values = 0;
  for (const ModelTensor& t : file.tensors) values += t.values.size();
  std::printf("path:          %s\n", path.c_str());
  std::printf("format:        s2d model file, version %u (%s)\n", file.format_version,
              file.format_version >= 2 ? "CRC-32 checksum verified" : "no checksum");
  std::printf("architecture:  %s\n", ArchitectureSummary(file.spec).c_str());
  std::printf("input:         %d channels, %dx%d (frames resized to height %d, centre crop)\n",
              file.spec.InputChannels(), file.spec.input_width, file.spec.input_height,
              file.spec.resize_height);
  std::printf("weights:       %zu tensors, %.2f M values\n", file.tensors.size(), values / 1e6);
  std::printf("spec:\n");
  std::istringstream spec(ModelSpecToText(file.spec));
  for (std::string line; std::getline(spec, line);) std::printf("  %s\n", line.c_str());
  std::printf("notes:\n");
  std::istringstream notes(file.notes.empty() ? "(none)" : file.notes);
  for (std::string line; std::getline(notes, line);) std::printf("  %s\n", line.c_str());
}

struct InfoRun {
  std::string path, format, camera;  // format, camera: "" = detected
  int samples = 10;

  template <class V>
  void VisitFields(V& v) {
    v("path", path);
    v("format", format);
    v("camera", camera);
    v("samples", samples);
  }
};

}  // namespace

void AddInfoCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "info",
      "Detect a dataset folder's layout and print format, frames, resolution, depth "
      "range, intrinsics and ground truth (see docs/datasets.md); or print a model "
      "file's (*.s2dm) architecture, preprocessing and notes");
  static std::string path, format, camera;
  static int samples = 10;
  cmd->add_option("path", path,
                  "dataset folder (TUM, frame-%06d, NYU raw / HDF5, KITTI, ...) or model file")
      ->required();
  cmd->add_option("--format", format,
                  "force a format: tum, frame, nyu_raw, nyu_h5, kitti, color_depth, images");
  cmd->add_option("--camera", camera,
                  "override intrinsics: fx,fy,cx,cy (pixels)[,k1,k2,p1,p2[,k3]] (OpenCV distortion)");
  cmd->add_option("--samples", samples, "frames sampled for the depth range (evenly spaced)")
      ->check(CLI::PositiveNumber);
  cmd->callback([] {
    PrintEffectiveConfig("info", InfoRun{path, format, camera, samples});
    // By content, so a model of any name is described; by name too, so a
    // corrupt .s2dm file is reported as a model file, not as a dataset.
    if (IsModelFile(path) || std::filesystem::path(path).extension() == kModelFileExtension) {
      return PrintModelInfo(path);
    }
    PrintInfo(path, ParseSequenceOptions(format, camera, ""), samples);
  });
}

}  // namespace s2d::app
