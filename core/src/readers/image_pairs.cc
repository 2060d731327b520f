// Single frames as <NAME>_color.* + <NAME>_depth.* pairs
// (../shared/data/single_frames). NAME's prefix picks the decoding:
// TUM (depth / 5000, fr1 camera), NYU (raw Kinect frame), SUN (SUN RGB-D
// bit-rotated millimetres, intrinsics guessed).
#include <map>
#include <opencv2/imgcodecs.hpp>

#include "readers/readers.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/frame_readers.h"
#include "s2d/core/image_io.h"

namespace s2d {

cv::Mat ReadSunRgbdDepth(const std::string& path) {
  const cv::Mat raw = ReadImageFile(path, cv::IMREAD_UNCHANGED, "depth image");
  if (raw.type() != CV_16UC1) ThrowFileError(path, "SUN RGB-D depth must be 16-bit single channel");
  cv::Mat depth(raw.size(), CV_32F);
  for (int r = 0; r < raw.rows; ++r) {
    const uint16_t* in = raw.ptr<uint16_t>(r);
    float* out = depth.ptr<float>(r);
    for (int c = 0; c < raw.cols; ++c) {
      // SUN RGB-D stores millimetres rotated right by 3 bits (its toolbox read3dPoints).
      const uint32_t d = in[c];
      const uint16_t mm = static_cast<uint16_t>(((d >> 3) | (d << 13)) & 0xFFFF);
      out[c] = mm / 1000.0f;
    }
  }
  return depth;
}

namespace readers {
namespace {

enum class PairKind { kTum, kNyu, kSun };

struct Pair {
  PairKind kind;
  std::string color, depth;
};

bool KindFromName(const std::string& name, PairKind* kind) {
  const std::string n = ToLower(name);
  if (HasPrefix(n, "tum")) {
    *kind = PairKind::kTum;
  } else if (HasPrefix(n, "nyu")) {
    *kind = PairKind::kNyu;
  } else if (HasPrefix(n, "sun")) {
    *kind = PairKind::kSun;
  } else {
    return false;
  }
  return true;
}

// <NAME>_color.<ext> -> NAME ("" when the file is not a colour image of a pair).
std::string PairName(const std::string& file, const char* role) {
  const std::string stem = Stem(file);
  const std::string suffix = std::string("_") + role;
  if (!HasSuffix(stem, suffix)) return "";
  return stem.substr(0, stem.size() - suffix.size());
}

std::map<std::string, Pair> FindPairs(const std::string& dir) {
  std::map<std::string, std::string> colors, depths;
  for (const std::string& n : ListDirectory(dir)) {
    const std::string c = PairName(n, "color"), d = PairName(n, "depth");
    if (!c.empty()) colors[c] = n;
    if (!d.empty()) depths[d] = n;
  }
  std::map<std::string, Pair> pairs;
  for (const auto& [name, color] : colors) {
    auto it = depths.find(name);
    if (it == depths.end()) continue;
    Pair p;
    p.color = JoinPath(dir, color);
    p.depth = JoinPath(dir, it->second);
    p.kind = PairKind::kTum;
    pairs[name] = p;
  }
  return pairs;
}

PinholeCamera SunGuessCamera() { return PinholeCamera::NyuColorUndistorted(); }

}  // namespace

bool LooksLikeImagePairs(const std::string& dir) { return !FindPairs(dir).empty(); }

std::unique_ptr<RgbdSequence> OpenImagePairs(const std::string& dir, const SequenceOptions& o) {
  std::map<std::string, Pair> pairs = FindPairs(dir);
  if (pairs.empty()) ThrowFileError(dir, "no <NAME>_color.* / <NAME>_depth.* image pairs");
  std::vector<FrameEntry> entries;
  std::string sources;
  for (auto& [name, pair] : pairs) {
    if (!KindFromName(name, &pair.kind)) {
      ThrowFileError(pair.color, "unknown dataset prefix '" + name +
                                     "': image pairs must be named TUM*, NYU* or SUN* "
                                     "to pick the depth decoding");
    }
    FrameEntry e;
    e.timestamp = static_cast<double>(entries.size());
    e.name = name;
    e.rgb_path = pair.color;
    e.depth_path = pair.depth;
    e.aux_path = pair.kind == PairKind::kTum ? "tum" : pair.kind == PairKind::kNyu ? "nyu" : "sun";
    entries.push_back(e);
    const char* source = pair.kind == PairKind::kTum ? "TUM fr1 calibration"
                         : pair.kind == PairKind::kNyu
                             ? "NYU toolbox colour camera (raw frame, distorted)"
                             : "GUESS: NYU Kinect v1 colour camera without distortion";
    sources += (sources.empty() ? "" : "; ") + name + ": " + source;
  }
  SequenceDescription d;
  d.format = "images";
  d.name = FolderName(dir);
  d.camera_source = "per frame from the name prefix (" + sources + ")";
  const std::string first = entries.front().aux_path;
  d.camera = first == "tum"   ? TumCamera(1)
             : first == "nyu" ? PinholeCamera::NyuColor()
                              : SunGuessCamera();
  if (o.camera) {
    d.camera = ResolveOverride(*o.camera, ReadImageSize(entries.front().rgb_path));
    d.camera_source = "given by the caller";
  }
  auto decode = [](const FrameEntry& e, RgbdFrame* f) {
    if (e.aux_path == "nyu") {
      *f = ReadNyuRawFrame(e.rgb_path, e.depth_path);
      return;
    }
    f->rgb = ReadRgb(e.rgb_path);
    if (e.aux_path == "tum") {
      f->depth = ReadDepth16(e.depth_path, 5000, -1, f->rgb.size());
      f->camera = TumCamera(1);
    } else {
      f->depth = ReadSunRgbdDepth(e.depth_path);
      CheckSameSize(f->depth, f->rgb.size(), e.depth_path, "depth image");
      f->camera = SunGuessCamera();
    }
    CheckSameSize(f->rgb, {f->camera.width(), f->camera.height()}, e.rgb_path, "colour image");
  };
  return std::make_unique<EntrySequence>(std::move(d), std::move(entries), decode, o.camera);
}

}  // namespace readers
}  // namespace s2d
