// "color/ depth/ pose.txt" layout (../shared/data/nyu_five, iclnuim_five):
// color/N.{png,jpg}, depth/N.pgm (16-bit big-endian mm) or depth/N.png
// (1/5000 m, TUM/ICL convention; depth_scale.txt overrides), optional pose.txt
// "tx ty tz qx qy qz qw" (camera-to-world), one line per frame.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "readers/readers.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/frame_readers.h"
#include "s2d/core/image_io.h"
#include "s2d/core/pose.h"

namespace s2d::readers {
namespace {

constexpr double kNominalRateHz = 30;  // the layout stores no time stamps

bool IsColorImage(const std::string& n) {
  const std::string e = Extension(n);
  return e == ".png" || e == ".jpg" || e == ".jpeg" || e == ".ppm";
}

// Numeric stems sort as numbers (1, 2, ..., 10), others as text.
bool StemLess(const std::string& a, const std::string& b) {
  const std::string sa = Stem(a), sb = Stem(b);
  const bool na = !sa.empty() && std::all_of(sa.begin(), sa.end(), ::isdigit);
  const bool nb = !sb.empty() && std::all_of(sb.begin(), sb.end(), ::isdigit);
  if (na && nb && sa.size() != sb.size()) return sa.size() < sb.size();
  return sa < sb;
}

cv::Mat ReadDepthAnyFormat(const std::string& path, double png_units_per_metre, cv::Size expected) {
  if (Extension(path) == ".pgm") {
    const cv::Mat raw = ReadNetpbm(path);  // standard big-endian
    if (raw.type() != CV_16UC1) ThrowFileError(path, "depth PGM is not 16-bit single channel");
    CheckSameSize(raw, expected, path, "depth image");
    cv::Mat depth;
    raw.convertTo(depth, CV_32F, 1.0 / 1000);
    return depth;
  }
  return ReadDepth16(path, png_units_per_metre, -1, expected);
}

}  // namespace

bool LooksLikeColorDepth(const std::string& dir) {
  return IsDirectory(JoinPath(dir, "color")) && IsDirectory(JoinPath(dir, "depth"));
}

std::unique_ptr<RgbdSequence> OpenColorDepth(const std::string& dir, const SequenceOptions& o) {
  const std::string color_dir = JoinPath(dir, "color"), depth_dir = JoinPath(dir, "depth");
  if (!IsDirectory(color_dir)) ThrowFileError(color_dir, "missing (color/ depth/ layout)");
  if (!IsDirectory(depth_dir)) ThrowFileError(depth_dir, "missing (color/ depth/ layout)");
  std::vector<std::string> colors;
  for (const std::string& n : ListDirectory(color_dir)) {
    if (IsColorImage(n)) colors.push_back(n);
  }
  if (colors.empty()) ThrowFileError(color_dir, "no colour images");
  std::sort(colors.begin(), colors.end(), StemLess);
  const std::vector<std::string> depth_names = ListDirectory(depth_dir);

  std::vector<FrameEntry> entries;
  for (size_t i = 0; i < colors.size(); ++i) {
    FrameEntry e;
    e.timestamp = i / kNominalRateHz;
    e.name = Stem(colors[i]);
    e.rgb_path = JoinPath(color_dir, colors[i]);
    for (const char* ext : {".pgm", ".png"}) {
      if (std::find(depth_names.begin(), depth_names.end(), e.name + ext) != depth_names.end()) {
        e.depth_path = JoinPath(depth_dir, e.name + ext);
        break;
      }
    }
    if (e.depth_path.empty()) {
      ThrowFileError(JoinPath(depth_dir, e.name + ".{pgm,png}"),
                     "missing depth image for " + e.rgb_path);
    }
    entries.push_back(e);
  }

  const std::string pose_txt = JoinPath(dir, "pose.txt");
  const bool has_gt = FileExists(pose_txt);
  if (has_gt) {
    const auto lines = ReadDataLines(pose_txt);
    if (lines.size() != entries.size()) {
      ThrowFileError(pose_txt, "has " + std::to_string(lines.size()) + " poses for " +
                                   std::to_string(entries.size()) + " frames");
    }
    for (size_t i = 0; i < lines.size(); ++i) {
      std::istringstream s(lines[i].second);
      double v[7];
      for (double& x : v) {
        if (!(s >> x) || !std::isfinite(x)) {
          ThrowFileError(pose_txt, "expected 'tx ty tz qx qy qz qw', got '" + lines[i].second + "'",
                         lines[i].first);
        }
      }
      const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
      if (!(q.norm() > 1e-6)) ThrowFileError(pose_txt, "zero quaternion", lines[i].first);
      entries[i].world_from_cam = PoseFromTq({v[0], v[1], v[2]}, q);
    }
  }

  double png_units = 5000;
  const std::string scale_txt = JoinPath(dir, "depth_scale.txt");
  if (FileExists(scale_txt)) {
    const auto lines = ReadDataLines(scale_txt);
    try {
      if (lines.size() != 1) throw std::invalid_argument("lines");
      png_units = std::stod(lines[0].second);
    } catch (const std::exception&) {
      ThrowFileError(scale_txt, "expected one number: depth PNG units per metre");
    }
    if (!(png_units > 0)) ThrowFileError(scale_txt, "depth units per metre must be > 0");
  }

  SequenceDescription d;
  d.format = "color_depth";
  d.name = FolderName(dir);
  d.has_ground_truth = has_gt;
  const cv::Size size = ReadImageSize(entries.front().rgb_path);
  const std::string name = ToLower(d.name);
  if (CameraFromCallerOrIntrinsicsFile(o, dir, size, &d)) {
    // caller's camera or intrinsics.txt
  } else if (name.find("nyu") != std::string::npos) {
    d.camera = PinholeCamera::NyuColorUndistorted();
    d.camera_source = "guess from the folder name 'nyu': NYU colour camera without distortion";
  } else if (name.find("icl") != std::string::npos) {
    d.camera = IclNuimCamera();
    d.camera_source = "guess from the folder name 'icl': ICL-NUIM";
  } else {
    ThrowFileError(dir,
                   "no intrinsics: add intrinsics.txt ('fx fy cx cy width height') or give "
                   "the camera (--camera fx,fy,cx,cy)");
  }
  if (size != cv::Size(d.camera.width(), d.camera.height())) {
    ThrowFileError(entries.front().rgb_path, "colour image is " + std::to_string(size.width) + "x" +
                                                 std::to_string(size.height) +
                                                 " but the intrinsics (" + d.camera_source +
                                                 ") are for " + std::to_string(d.camera.width()) +
                                                 "x" + std::to_string(d.camera.height()));
  }
  const PinholeCamera camera = d.camera;
  auto decode = [camera, png_units](const FrameEntry& e, RgbdFrame* f) {
    f->rgb = ReadRgb(e.rgb_path);
    CheckSameSize(f->rgb, {camera.width(), camera.height()}, e.rgb_path, "colour image");
    f->depth = ReadDepthAnyFormat(e.depth_path, png_units, f->rgb.size());
    f->camera = camera;
  };
  return std::make_unique<EntrySequence>(std::move(d), std::move(entries), decode, std::nullopt);
}

}  // namespace s2d::readers
