// NYU Depth v2 raw scene folders (INDEX.txt, r-<t>-<n>.ppm, d-<t>-<n>.pgm) and
// the frame decoder they share with single_frames: little-endian Kinect
// disparity -> metres -> projected into the colour camera (toolbox semantics).
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <map>

#include "readers/readers.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/frame_readers.h"

namespace s2d {

namespace {

constexpr int kNyuWidth = 640, kNyuHeight = 480;
constexpr double kDepthParam1 = 351.3, kDepthParam2 = 1092.5;  // toolbox camera_params.m

void CheckNyuSize(const cv::Mat& image, const std::string& path) {
  readers::CheckSameSize(image, {kNyuWidth, kNyuHeight}, path, "NYU raw image");
}

}  // namespace

cv::Mat ReadNyuRawDisparity(const std::string& depth_pgm) {
  const cv::Mat raw = ReadNetpbm(depth_pgm, /*little_endian=*/true);
  if (raw.type() != CV_16UC1) ThrowFileError(depth_pgm, "NYU raw depth must be a 16-bit PGM");
  CheckNyuSize(raw, depth_pgm);
  return raw;
}

cv::Mat NyuDisparityToDepth(const cv::Mat& disparity) {
  Require(disparity.type() == CV_16UC1, "NyuDisparityToDepth: expected CV_16UC1 disparity");
  cv::Mat depth(disparity.size(), CV_32F);
  for (int r = 0; r < disparity.rows; ++r) {
    const uint16_t* d = disparity.ptr<uint16_t>(r);
    float* out = depth.ptr<float>(r);
    for (int c = 0; c < disparity.cols; ++c) {
      if (d[c] >= kNyuNoDisparity) {
        out[c] = 0;
        continue;
      }
      const double z = kDepthParam1 / (kDepthParam2 - d[c]);
      // Toolbox: clamp to [0, maxDepth]; disparities beyond 1092.5 give z < 0 -> none.
      out[c] = static_cast<float>(z < 0 ? 0 : std::min(z, kNyuMaxDepth));
    }
  }
  return depth;
}

PinholeCamera NyuDepthCamera() {
  Distortion d;
  d.k1 = -9.9897236553084481e-02;
  d.k2 = 3.9065324602765344e-01;
  d.p1 = 1.9290592870229277e-03;
  d.p2 = -1.9422022475975055e-03;
  d.k3 = -5.1031725053400578e-01;
  return PinholeCamera(5.8262448167737955e+02, 5.8269103270988637e+02, 3.1304475870804731e+02,
                       2.3844389626620386e+02, kNyuWidth, kNyuHeight, d);
}

Eigen::Isometry3d NyuRgbFromDepth() {
  // camera_params.m: R = -[v]; R = reshape(R, [3 3]) (column-major); R = inv(R');
  // T = [t_x; t_z; t_y]; the toolbox maps p_rgb' = R * p_depth + T. That R is
  // close to -I (det -1 times a rotation): the toolbox's points come out with
  // negative z and its projection x/z hides the sign. The same pixels come from
  // the proper rigid motion p_rgb = -p_rgb' = (-R) p_depth - T, used here.
  const double v[9] = {9.9997798940829263e-01,  5.0518419386157446e-03, 4.3011152014118693e-03,
                       -5.0359919480810989e-03, 9.9998051861143999e-01, -3.6879781309514218e-03,
                       -4.3196624923060242e-03, 3.6662365748484798e-03, 9.9998394948385538e-01};
  Eigen::Matrix3d filled;
  for (int c = 0; c < 3; ++c) {
    for (int r = 0; r < 3; ++r) filled(r, c) = -v[3 * c + r];  // column-major fill
  }
  const Eigen::Matrix3d r_toolbox = filled.transpose().inverse();
  const double t_x = 2.5031875059141302e-02, t_z = -2.9342312935846411e-04,
               t_y = 6.6238747008330102e-04;
  const Eigen::Vector3d t_toolbox(t_x, t_z, t_y);  // the toolbox's own (odd) order
  Eigen::Isometry3d rgb_from_depth = Eigen::Isometry3d::Identity();
  rgb_from_depth.linear() = -r_toolbox;
  rgb_from_depth.translation() = -t_toolbox;
  return rgb_from_depth;
}

cv::Mat ProjectNyuDepthToRgb(const cv::Mat& depth_m) {
  Require(depth_m.type() == CV_32F && depth_m.cols == kNyuWidth && depth_m.rows == kNyuHeight,
          "ProjectNyuDepthToRgb: expected 640x480 CV_32F depth of the NYU depth camera");
  // The depth pixels' rays, computed once (Gauss-Newton undistortion of 300k
  // pixels costs ~0.1 s).
  static const std::vector<Eigen::Vector2f> rays = readers::PixelRays(NyuDepthCamera());
  return readers::ProjectDepthAlongRays(depth_m, rays, PinholeCamera::NyuColor(),
                                        NyuRgbFromDepth());
}

RgbdFrame ReadNyuRawFrame(const std::string& rgb_ppm, const std::string& depth_pgm) {
  RgbdFrame frame;
  frame.rgb = ReadNetpbm(rgb_ppm);
  if (frame.rgb.type() != CV_8UC3) ThrowFileError(rgb_ppm, "NYU raw colour must be an 8-bit PPM");
  CheckNyuSize(frame.rgb, rgb_ppm);
  frame.depth = ProjectNyuDepthToRgb(NyuDisparityToDepth(ReadNyuRawDisparity(depth_pgm)));
  frame.camera = PinholeCamera::NyuColor();
  frame.name = readers::Stem(rgb_ppm);
  return frame;
}

namespace readers {
namespace {

constexpr double kNyuSyncMaxDt = 0.05;  // s; Kinect colour and depth both run at 30 Hz

struct RawFile {
  char kind;  // 'r', 'd', 'a'
  double timestamp;
  std::string name;
};

// "r-1294886362.677570-3144091341.ppm" -> kind r, timestamp 1294886362.67757.
bool ParseRawName(const std::string& name, RawFile* out) {
  if (name.size() < 5 || name[1] != '-') return false;
  const char kind = name[0];
  const std::string ext = Extension(name);
  if (!((kind == 'r' && ext == ".ppm") || (kind == 'd' && ext == ".pgm") ||
        (kind == 'a' && ext == ".dump"))) {
    return false;
  }
  const size_t dash = name.find('-', 2);
  if (dash == std::string::npos) return false;
  try {
    size_t used = 0;
    const std::string t = name.substr(2, dash - 2);
    out->timestamp = std::stod(t, &used);
    if (used != t.size() || !std::isfinite(out->timestamp)) return false;
  } catch (const std::exception&) {
    return false;
  }
  out->kind = kind;
  out->name = name;
  return true;
}

}  // namespace

bool LooksLikeNyuRaw(const std::string& dir) {
  if (FileExists(JoinPath(dir, "INDEX.txt"))) return true;
  for (const std::string& n : ListDirectory(dir)) {
    RawFile f;
    if (ParseRawName(n, &f) && f.kind == 'r') return true;
  }
  return false;
}

std::unique_ptr<RgbdSequence> OpenNyuRaw(const std::string& dir, const SequenceOptions& o) {
  std::vector<RawFile> rgb, depth;
  const std::string index = JoinPath(dir, "INDEX.txt");
  auto add = [&](const RawFile& f) {
    if (f.kind == 'r') rgb.push_back(f);
    if (f.kind == 'd') depth.push_back(f);
  };
  if (FileExists(index)) {
    for (const auto& [number, line] : ReadDataLines(index)) {
      std::string name = line;
      while (!name.empty() && (name.back() == ' ' || name.back() == '\t')) name.pop_back();
      RawFile f;
      if (!ParseRawName(name, &f)) {
        ThrowFileError(index,
                       "expected a file name like r-<time>-<n>.ppm, d-<time>-<n>.pgm or "
                       "a-<time>-<n>.dump, got '" +
                           line + "'",
                       number);
      }
      if (f.kind != 'a' && !FileExists(JoinPath(dir, name))) {
        ThrowFileError(JoinPath(dir, name),
                       "listed in INDEX.txt line " + std::to_string(number) + " but missing");
      }
      add(f);
    }
  } else {
    for (const std::string& n : ListDirectory(dir)) {
      RawFile f;
      if (ParseRawName(n, &f)) add(f);
    }
  }
  if (rgb.empty()) ThrowFileError(dir, "NYU raw scene without r-*.ppm colour images");
  if (depth.empty()) ThrowFileError(dir, "NYU raw scene without d-*.pgm depth images");
  auto by_time = [](const RawFile& a, const RawFile& b) { return a.timestamp < b.timestamp; };
  std::sort(rgb.begin(), rgb.end(), by_time);
  std::sort(depth.begin(), depth.end(), by_time);

  // As the toolbox's get_synched_frames: every depth frame takes the colour frame
  // nearest in time.
  std::vector<FrameEntry> entries;
  for (const RawFile& d : depth) {
    auto it = std::lower_bound(rgb.begin(), rgb.end(), d, by_time);
    const RawFile* best = nullptr;
    if (it != rgb.end()) best = &*it;
    if (it != rgb.begin()) {
      const RawFile* prev = &*(it - 1);
      if (!best || d.timestamp - prev->timestamp < best->timestamp - d.timestamp) best = prev;
    }
    if (!best || std::abs(best->timestamp - d.timestamp) > kNyuSyncMaxDt) continue;
    FrameEntry e;
    e.timestamp = best->timestamp;
    e.name = Stem(best->name);
    e.rgb_path = JoinPath(dir, best->name);
    e.depth_path = JoinPath(dir, d.name);
    entries.push_back(e);
  }
  if (entries.empty()) {
    ThrowFileError(
        dir, "no depth frame has a colour frame within " + std::to_string(kNyuSyncMaxDt) + " s");
  }
  SequenceDescription desc;
  desc.format = "nyu_raw";
  desc.name = FolderName(dir);
  desc.camera = PinholeCamera::NyuColor();
  desc.camera_source = "NYU toolbox calibration (colour camera, distorted)";
  if (o.camera) {
    desc.camera = ResolveOverride(*o.camera, {kNyuWidth, kNyuHeight});
    desc.camera_source = "given by the caller";
  }
  auto decode = [](const FrameEntry& e, RgbdFrame* f) {
    *f = ReadNyuRawFrame(e.rgb_path, e.depth_path);
  };
  return std::make_unique<EntrySequence>(std::move(desc), std::move(entries), decode, o.camera);
}

}  // namespace readers
}  // namespace s2d
