// Format detection and dispatch to the readers in src/readers/ (one per layout).
#include "s2d/core/dataset.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <vector>

#include "readers/readers.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/limits.h"
#include "s2d/core/text.h"

namespace s2d {
namespace {

using Opener =
    std::function<std::unique_ptr<RgbdSequence>(const std::string&, const SequenceOptions&)>;
struct Layout {
  const char* format;
  bool (*probe)(const std::string&);
  Opener open;
};

// Probe order matters only for folders that match several layouts: explicit
// index files first, generic image pairs last.
const std::vector<Layout>& Layouts() {
  static const std::vector<Layout> layouts = {
      {"tum", readers::LooksLikeTum, readers::OpenTum},
      {"nyu_raw", readers::LooksLikeNyuRaw, readers::OpenNyuRaw},
      {"frame", readers::LooksLikeFrameLayout, readers::OpenFrameLayout},
      {"kitti", readers::LooksLikeKitti, readers::OpenKitti},
      {"color_depth", readers::LooksLikeColorDepth, readers::OpenColorDepth},
      {"nyu_h5", readers::LooksLikeNyuH5, readers::OpenNyuH5},
      {"images", readers::LooksLikeImagePairs, readers::OpenImagePairs},
  };
  return layouts;
}

std::string KnownFormats() {
  std::string s;
  for (const Layout& l : Layouts()) s += (s.empty() ? "" : ", ") + std::string(l.format);
  return s;
}

const Layout* Probe(const std::string& dir) {
  for (const Layout& l : Layouts()) {
    if (l.probe(dir)) return &l;
  }
  return nullptr;
}

// Finds the folder holding a known layout: `path` itself, or the single chain of
// sub-folders below it (nyu_h5 -> nyudepthv2/val/official). Several candidate
// sub-folders are an error listing them, not a silent choice.
std::string Resolve(const std::string& path, const Layout** layout) {
  if (!FileExists(path) && !IsDirectory(path)) ThrowFileError(path, "does not exist");
  if (!IsDirectory(path)) ThrowFileError(path, "is a file; give the dataset folder");
  std::string dir = path;
  for (int depth = 0; depth < 8; ++depth) {
    const std::vector<std::string> names = ListDirectory(dir);
    if (names.empty()) ThrowFileError(dir, "empty folder");
    *layout = Probe(dir);
    if (*layout) return dir;
    std::vector<std::string> subdirs;
    bool has_files = false;
    for (const std::string& n : names) {
      if (IsDirectory(JoinPath(dir, n))) {
        subdirs.push_back(n);
      } else if (!n.empty() && n[0] != '.') {
        has_files = true;
      }
    }
    if (subdirs.size() == 1 && !has_files) {
      dir = JoinPath(dir, subdirs[0]);
      continue;
    }
    if (subdirs.size() > 1) {
      std::string list;
      for (size_t i = 0; i < subdirs.size() && i < 8; ++i) list += (i ? ", " : "") + subdirs[i];
      if (subdirs.size() > 8) list += ", ...";
      ThrowFileError(dir, "unknown dataset layout; it has " + std::to_string(subdirs.size()) +
                              " sub-folders (" + list + "): give one of them");
    }
    break;
  }
  ThrowFileError(dir,
                 "unknown dataset layout (known: " + KnownFormats() + "; see docs/datasets.md)");
}

// Frames first, first + step, ... (< end) of another sequence.
class FrameRangeSequence : public RgbdSequence {
 public:
  FrameRangeSequence(std::unique_ptr<RgbdSequence> base, const FrameRange& range,
                     const std::string& suffix)
      : base_(std::move(base)), range_(range), suffix_(suffix) {}
  std::string Format() const override { return base_->Format(); }
  std::string Name() const override { return base_->Name() + suffix_; }
  size_t size() const override { return (range_.end - range_.first + range_.step - 1) / range_.step; }
  RgbdFrame Frame(size_t i) const override {
    Require(i < size(), Name() + ": frame " + std::to_string(i) + " is out of range");
    return base_->Frame(range_.first + i * range_.step);
  }
  PinholeCamera Camera() const override { return base_->Camera(); }
  std::string CameraSource() const override { return base_->CameraSource(); }
  bool HasGroundTruthPoses() const override { return base_->HasGroundTruthPoses(); }
  bool HasDepth() const override { return base_->HasDepth(); }

 private:
  std::unique_ptr<RgbdSequence> base_;
  FrameRange range_;
  std::string suffix_;
};

// "" -> fallback; otherwise a non-negative decimal integer.
size_t ParseRangeBound(const std::string& text, size_t fallback, const std::string& path) {
  if (text.empty()) return fallback;
  char* end = nullptr;
  const unsigned long long v = std::strtoull(text.c_str(), &end, 10);
  if (*end != 0 || text[0] == '-' || text[0] == '+')
    ThrowFileError(path, "frame range: '" + text + "' is not a frame number");
  return static_cast<size_t>(v);
}

std::unique_ptr<RgbdSequence> OpenFolder(const std::string& path, const SequenceOptions& options) {
  if (!options.format.empty()) {
    for (const Layout& l : Layouts()) {
      if (options.format != l.format) continue;
      if (!IsDirectory(path)) ThrowFileError(path, "is not a folder");
      return l.open(path, options);
    }
    throw Error("unknown dataset format '" + options.format + "' (known: " + KnownFormats() + ")");
  }
  const Layout* layout = nullptr;
  const std::string dir = Resolve(path, &layout);
  return layout->open(dir, options);
}

}  // namespace

std::string SplitFrameRange(const std::string& path, FrameRange* range, bool* has_range) {
  *has_range = false;
  *range = FrameRange();
  const size_t open = path.rfind('[');
  if (path.empty() || path.back() != ']' || open == std::string::npos) return path;
  // A folder whose name really ends in "[...]" is taken as it is.
  if (IsDirectory(path)) return path;
  const std::string inside = path.substr(open + 1, path.size() - open - 2);
  const std::vector<std::string> parts = Split(inside, ':');
  if (parts.size() < 2 || parts.size() > 3)
    ThrowFileError(path, "frame range must be [first:end] or [first:end:step]");
  range->first = ParseRangeBound(parts[0], 0, path);
  range->end = ParseRangeBound(parts[1], 0, path);
  range->step = parts.size() == 3 ? ParseRangeBound(parts[2], 1, path) : 1;
  if (range->step == 0) ThrowFileError(path, "frame range: the step must be >= 1");
  if (range->end != 0 && range->end <= range->first)
    ThrowFileError(path, "frame range: the end must be after the first frame");
  *has_range = true;
  return path.substr(0, open);
}

std::string DetectSequenceFormat(const std::string& path) {
  FrameRange range;
  bool has_range = false;
  const Layout* layout = nullptr;
  Resolve(SplitFrameRange(path, &range, &has_range), &layout);
  return layout->format;
}

std::unique_ptr<RgbdSequence> OpenSequence(const std::string& path,
                                           const SequenceOptions& options) {
  FrameRange range;
  bool has_range = false;
  const std::string folder = SplitFrameRange(path, &range, &has_range);
  auto sequence = OpenFolder(folder, options);
  if (options.depth_registration)
    sequence = readers::WithRegisteredDepth(std::move(sequence), *options.depth_registration);
  if (!has_range) return sequence;
  const size_t n = sequence->size();
  if (range.end == 0 || range.end > n) range.end = n;
  if (range.first >= range.end)
    ThrowFileError(path, "frame range starts at frame " + std::to_string(range.first) +
                             " but the sequence has " + std::to_string(n) + " frames");
  return std::make_unique<FrameRangeSequence>(std::move(sequence), range,
                                              path.substr(folder.size()));
}

PinholeCamera ParseCamera(const std::string& text, const std::string& what) {
  const std::vector<double> v = ParseNumbers(text, what);
  if ((v.size() != 4 && v.size() != 8 && v.size() != 9) || v[0] == 0 || v[1] == 0) {
    throw Error(what + " '" + text +
                "': expected fx,fy,cx,cy with fx, fy non-zero, optionally followed by "
                "OpenCV's distortion k1,k2,p1,p2[,k3]");
  }
  Distortion distortion;
  if (v.size() >= 8) distortion = {v[4], v[5], v[6], v[7], v.size() == 9 ? v[8] : 0.0};
  const PinholeCamera camera(v[0], v[1], v[2], v[3], 0, 0, distortion);
  CheckIntrinsics(camera, what + " '" + text + "'");
  return camera;
}

DepthRegistration ParseDepthRegistration(const std::string& text, const std::string& what) {
  const std::vector<double> v = ParseNumbers(text, what);
  const bool finite = std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
  if (v.size() != 7 || !finite || v[0] == 0 || v[1] == 0) {
    throw Error(what + " '" + text +
                "': expected fx,fy,cx,cy,x,y,z: the depth images' intrinsics (fx, fy non-zero) "
                "and where the colour camera sits in the depth camera's frame, in metres "
                "(e.g. 585,585,320,240,0.03,0,0; scripts/rgbd_edge_alignment.py estimates them)");
  }
  DepthRegistration r;
  r.depth_camera = PinholeCamera(v[0], v[1], v[2], v[3], 0, 0);
  CheckIntrinsics(r.depth_camera, what + " '" + text + "'");
  r.depth_from_colour.translation() = Eigen::Vector3d(v[4], v[5], v[6]);
  return r;
}

}  // namespace s2d
