// Shared pieces of the dataset readers: the generic lazy sequence, small path
// and text helpers, intrinsics files and the Netpbm reader.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "readers/readers.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/frame_readers.h"
#include "s2d/core/image_io.h"
#include "s2d/core/limits.h"

namespace fs = std::filesystem;

namespace s2d {
namespace readers {

EntrySequence::EntrySequence(SequenceDescription description, std::vector<FrameEntry> entries,
                             FrameDecoder decoder, std::optional<PinholeCamera> override_camera)
    : d_(std::move(description)),
      entries_(std::move(entries)),
      decoder_(std::move(decoder)),
      override_(std::move(override_camera)) {
  if (entries_.empty()) ThrowFileError(d_.name, "sequence has no frames");
  // Every layout's camera passes here, whatever its source (file, flag, default).
  CheckIntrinsics(d_.camera, d_.name + ": camera (" + d_.camera_source + ")");
  if (override_) CheckIntrinsics(*override_, d_.name + ": camera given by the caller");
}

RgbdFrame EntrySequence::Frame(size_t i) const {
  if (i >= entries_.size()) {
    throw Error(d_.name + ": frame " + std::to_string(i) + " out of range (sequence has " +
                std::to_string(entries_.size()) + " frames)");
  }
  const FrameEntry& e = entries_[i];
  RgbdFrame frame;
  decoder_(e, &frame);
  frame.timestamp = e.timestamp;
  frame.name = e.name;
  frame.world_from_cam = e.world_from_cam;
  if (override_) {
    frame.camera = ResolveOverride(
        *override_, frame.rgb.empty() ? cv::Size(frame.camera.width(), frame.camera.height())
                                      : frame.rgb.size());
  }
  return frame;
}

std::string FolderName(const std::string& path) {
  fs::path p = fs::path(path).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  if (p.filename() == "." || p.filename().empty()) p = fs::absolute(p).lexically_normal();
  std::string name = p.filename().string();
  return name.empty() ? path : name;
}

std::string ToLower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool HasPrefix(const std::string& s, const std::string& prefix) {
  return s.size() >= prefix.size() && s.compare(0, prefix.size(), prefix) == 0;
}

bool HasSuffix(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string Stem(const std::string& file_name) { return fs::path(file_name).stem().string(); }

std::string Extension(const std::string& file_name) {
  return ToLower(fs::path(file_name).extension().string());
}

std::vector<std::pair<int, std::string>> ReadDataLines(const std::string& path) {
  std::ifstream in(path);
  if (!in) ThrowFileError(path, "cannot open file");
  std::vector<std::pair<int, std::string>> lines;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    lines.emplace_back(number, line);
  }
  return lines;
}

std::vector<double> ParseNumbers(const std::string& text, const std::string& path, int line) {
  std::istringstream s(text);
  std::vector<double> v;
  std::string token;
  while (s >> token) {
    try {
      size_t used = 0;
      v.push_back(std::stod(token, &used));
      if (used != token.size()) throw std::invalid_argument(token);
    } catch (const std::exception&) {
      ThrowFileError(path, "not a number: '" + token + "'", line);
    }
  }
  return v;
}

cv::Size ReadImageSize(const std::string& path) {
  if (!FileExists(path)) ThrowFileError(path, "image does not exist");
  if (const auto header = CheckImageFile(path)) return {header->width, header->height};
  return ReadImageFile(path, cv::IMREAD_UNCHANGED, "image").size();
}

PinholeCamera ResolveOverride(const PinholeCamera& c, cv::Size size) {
  if (c.width() > 0 && c.height() > 0) return c;
  return PinholeCamera(c.fx(), c.fy(), c.cx(), c.cy(), size.width, size.height, c.distortion());
}

void CheckSameSize(const cv::Mat& image, cv::Size expected, const std::string& path,
                   const std::string& what) {
  if (image.size() == expected) return;
  ThrowFileError(path, what + " is " + std::to_string(image.cols) + "x" +
                           std::to_string(image.rows) + ", expected " +
                           std::to_string(expected.width) + "x" + std::to_string(expected.height));
}

PinholeCamera TumCamera(int freiburg) {
  // https://vision.in.tum.de/data/datasets/rgbd-dataset/file_formats (ROS default 525 for others).
  switch (freiburg) {
    case 1:
      return PinholeCamera(517.3, 516.5, 318.6, 255.3, 640, 480,
                           {0.2624, -0.9531, -0.0054, 0.0026, 1.1633});
    case 2:
      return PinholeCamera(520.9, 521.0, 325.1, 249.7, 640, 480,
                           {0.2312, -0.7849, -0.0033, -0.0001, 0.9172});
    case 3:
      return PinholeCamera(535.4, 539.2, 320.1, 247.6, 640, 480);
    default:
      return PinholeCamera(525.0, 525.0, 319.5, 239.5, 640, 480);
  }
}

// ICL-NUIM renders with a negative fy (its y axis points up in the image).
PinholeCamera IclNuimCamera() { return PinholeCamera(481.2, -480.0, 319.5, 239.5, 640, 480); }

bool CameraFromCallerOrIntrinsicsFile(const SequenceOptions& options, const std::string& dir,
                                      cv::Size image_size, SequenceDescription* d) {
  if (options.camera) {
    d->camera = ResolveOverride(*options.camera, image_size);
    d->camera_source = "given by the caller";
    return true;
  }
  const std::string file = JoinPath(dir, "intrinsics.txt");
  if (FileExists(file)) {
    d->camera = ReadIntrinsicsFile(file);
    d->camera_source = "intrinsics.txt";
    return true;
  }
  return false;
}

}  // namespace readers

PinholeCamera ReadIntrinsicsFile(const std::string& path) {
  if (!FileExists(path)) ThrowFileError(path, "intrinsics file does not exist");
  const auto lines = readers::ReadDataLines(path);
  if (lines.empty()) ThrowFileError(path, "intrinsics file is empty");
  if (lines.size() > 1) {
    ThrowFileError(path, "expected one line 'fx fy cx cy width height [k1 k2 p1 p2 k3]'",
                   lines[1].first);
  }
  const std::vector<double> v = readers::ParseNumbers(lines[0].second, path, lines[0].first);
  if (v.size() != 6 && v.size() != 11) {
    ThrowFileError(path,
                   "expected 6 or 11 numbers 'fx fy cx cy width height [k1 k2 p1 p2 k3]', got " +
                       std::to_string(v.size()),
                   lines[0].first);
  }
  if (v[0] == 0 || v[1] == 0 || !(v[4] >= 1) || !(v[5] >= 1) || v[4] != std::floor(v[4]) ||
      v[5] != std::floor(v[5]) || v[4] > kMaxFrameSide || v[5] > kMaxFrameSide) {
    ThrowFileError(path, "fx, fy must be non-zero and width, height positive integers",
                   lines[0].first);
  }
  Distortion d;
  if (v.size() == 11) d = {v[6], v[7], v[8], v[9], v[10]};
  const PinholeCamera camera(v[0], v[1], v[2], v[3], static_cast<int>(v[4]),
                             static_cast<int>(v[5]), d);
  CheckIntrinsics(camera, path + ":" + std::to_string(lines[0].first));
  return camera;
}

void WriteIntrinsicsFile(const std::string& path, const PinholeCamera& c) {
  std::ostringstream s;
  s << "# fx fy cx cy width height [k1 k2 p1 p2 k3] (pixels)\n" << std::setprecision(17);
  s << c.fx() << " " << c.fy() << " " << c.cx() << " " << c.cy() << " " << c.width() << " "
    << c.height();
  if (c.HasDistortion()) {
    const Distortion& d = c.distortion();
    s << " " << d.k1 << " " << d.k2 << " " << d.p1 << " " << d.p2 << " " << d.k3;
  }
  s << "\n";
  AtomicWriteText(path, s.str());
}

Eigen::Matrix3d ReadMatrix3x3File(const std::string& path) {
  if (!FileExists(path)) ThrowFileError(path, "matrix file does not exist");
  std::istringstream in(ReadTextFile(path));
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      if (!(in >> m(r, c))) ThrowFileError(path, "expected 9 numbers (a 3x3 matrix)");
    }
  }
  double extra;
  if (in >> extra) ThrowFileError(path, "more than 9 numbers (expected a 3x3 matrix)");
  if (!m.allFinite() || m(0, 0) == 0 || m(1, 1) == 0 || std::abs(m(2, 2) - 1) > 1e-9) {
    ThrowFileError(path, "not an intrinsics matrix [fx 0 cx; 0 fy cy; 0 0 1]");
  }
  CheckIntrinsics(PinholeCamera(m(0, 0), m(1, 1), m(0, 2), m(1, 2), 0, 0), path);
  return m;
}

cv::Mat ReadNetpbm(const std::string& path, bool little_endian) {
  CheckImageFile(path);  // size limits and the data's length, before allocating
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowFileError(path, FileExists(path) ? "cannot open image" : "image does not exist");
  std::string magic, w, h, maxval;
  // The magic number opens the file (a comment may not come first): the
  // header CheckImageFile checked.
  if (in.peek() != 'P' || !readers::PnmHeaderToken(in, &magic) ||
      (magic != "P5" && magic != "P6")) {
    ThrowFileError(path, "not a binary PGM/PPM file (expected P5 or P6)");
  }
  if (!readers::PnmHeaderToken(in, &w) || !readers::PnmHeaderToken(in, &h) ||
      !readers::PnmHeaderToken(in, &maxval)) {
    ThrowFileError(path, "truncated PGM/PPM header");
  }
  // PnmHeaderToken consumed exactly one whitespace character after maxval, as the format says.
  const int width = readers::PnmNumber(w, path), height = readers::PnmNumber(h, path);
  const int max_value = readers::PnmNumber(maxval, path);
  CheckFrameSize(width, height, path);
  if (max_value <= 0 || max_value > 65535) {
    ThrowFileError(path, "bad PGM/PPM header '" + magic + " " + w + " " + h + " " + maxval + "'");
  }
  const int channels = magic == "P6" ? 3 : 1;
  const bool wide = max_value > 255;
  cv::Mat image(height, width, CV_MAKETYPE(wide ? CV_16U : CV_8U, channels));
  const size_t bytes = static_cast<size_t>(width) * height * channels * (wide ? 2 : 1);
  in.read(reinterpret_cast<char*>(image.data), static_cast<std::streamsize>(bytes));
  if (static_cast<size_t>(in.gcount()) != bytes) {
    ThrowFileError(path, "truncated image data: " + std::to_string(in.gcount()) + " of " +
                             std::to_string(bytes) + " bytes for " + std::to_string(width) + "x" +
                             std::to_string(height));
  }
  if (wide) {
    uint16_t* p = image.ptr<uint16_t>();
    const size_t n = bytes / 2;
    const uint8_t* raw = image.ptr<uint8_t>();
    for (size_t i = 0; i < n; ++i) {
      const uint8_t b0 = raw[2 * i], b1 = raw[2 * i + 1];
      p[i] = little_endian ? static_cast<uint16_t>(b0 | (b1 << 8))
                           : static_cast<uint16_t>((b0 << 8) | b1);
    }
  }
  return image;
}

}  // namespace s2d
