// KITTI frames: image_2/<n>.png + velodyne/<n>.bin + calib/<n>.txt (object
// benchmark) or calib.txt (odometry sequence). Produces RGB and sparse LiDAR
// depth in camera 2; no dense depth.
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "readers/readers.h"
#include "s2d/core/error.h"
#include "s2d/core/limits.h"
#include "s2d/core/file_util.h"
#include "s2d/core/frame_readers.h"
#include "s2d/core/image_io.h"

namespace s2d {

KittiCalibration ReadKittiCalibration(const std::string& path) {
  if (!FileExists(path)) ThrowFileError(path, "calibration file does not exist");
  std::map<std::string, std::pair<int, std::vector<double>>> values;
  for (const auto& [number, line] : readers::ReadDataLines(path)) {
    const size_t colon = line.find(':');
    if (colon == std::string::npos) {
      ThrowFileError(path, "expected 'KEY: numbers', got '" + line + "'", number);
    }
    values[line.substr(0, colon)] = {number,
                                     readers::ParseNumbers(line.substr(colon + 1), path, number)};
  }
  auto get = [&](const std::vector<std::string>& keys, size_t count,
                 bool required) -> const std::vector<double>* {
    for (const std::string& key : keys) {
      auto it = values.find(key);
      if (it == values.end()) continue;
      if (it->second.second.size() != count) {
        ThrowFileError(path,
                       key + " has " + std::to_string(it->second.second.size()) +
                           " numbers, expected " + std::to_string(count),
                       it->second.first);
      }
      return &it->second.second;
    }
    if (required) ThrowFileError(path, "missing " + keys.front());
    return nullptr;
  };
  KittiCalibration calib;
  const std::vector<double>* p2 = get({"P2"}, 12, true);
  const std::vector<double>* tr = get({"Tr_velo_to_cam", "Tr"}, 12, true);
  const std::vector<double>* r0 = get({"R0_rect"}, 9, false);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) {
      calib.p2(r, c) = (*p2)[4 * r + c];
      calib.velo_to_cam(r, c) = (*tr)[4 * r + c];
    }
    if (r0) {
      for (int c = 0; c < 3; ++c) calib.r0_rect(r, c) = (*r0)[3 * r + c];
    }
  }
  if (!calib.p2.allFinite() || !calib.velo_to_cam.allFinite() || !calib.r0_rect.allFinite()) {
    ThrowFileError(path, "P2, Tr_velo_to_cam and R0_rect must be finite numbers");
  }
  if (!(calib.p2(0, 0) > 0) || !(calib.p2(1, 1) > 0) || std::abs(calib.p2(2, 2) - 1) > 1e-6) {
    ThrowFileError(path, "P2 is not a rectified projection matrix");
  }
  return calib;
}

cv::Mat ReadVelodyneBin(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) ThrowFileError(path, FileExists(path) ? "cannot open" : "velodyne scan does not exist");
  const std::streamsize bytes = in.tellg();
  if (bytes <= 0 || bytes % 16 != 0) {
    ThrowFileError(path, "size " + std::to_string(bytes) +
                             " bytes is not a positive multiple of 16 (float32 x y z r)");
  }
  cv::Mat points(static_cast<int>(bytes / 16), 4, CV_32F);
  in.seekg(0);
  in.read(reinterpret_cast<char*>(points.data), bytes);
  if (in.gcount() != bytes) ThrowFileError(path, "truncated read");
  // A scanner never reports NaN or inf: such a file is corrupt.
  int bad = 0;
  for (int i = 0; i < points.rows; ++i) {
    const float* p = points.ptr<float>(i);
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) ++bad;
  }
  if (bad > 0) {
    ThrowFileError(path, std::to_string(bad) + " of " + std::to_string(points.rows) +
                             " points have a non-finite coordinate (corrupt scan)");
  }
  return points;
}

PinholeCamera KittiCamera2(const KittiCalibration& calib, cv::Size size) {
  return PinholeCamera(calib.p2(0, 0), calib.p2(1, 1), calib.p2(0, 2), calib.p2(1, 2), size.width,
                       size.height);
}

cv::Mat ProjectLidarToCamera2(const cv::Mat& points, const KittiCalibration& calib, cv::Size size) {
  Require(points.type() == CV_32F && points.cols >= 3,
          "ProjectLidarToCamera2: points must be N x (3 or 4) CV_32F");
  Eigen::Matrix4d velo_to_cam = Eigen::Matrix4d::Identity();
  velo_to_cam.topRows<3>() = calib.velo_to_cam;
  Eigen::Matrix4d rect = Eigen::Matrix4d::Identity();
  rect.topLeftCorner<3, 3>() = calib.r0_rect;
  const Eigen::Matrix<double, 3, 4> proj = calib.p2 * rect * velo_to_cam;
  cv::Mat depth(size, CV_32F, cv::Scalar(0));
  for (int i = 0; i < points.rows; ++i) {
    const float* p = points.ptr<float>(i);
    const Eigen::Vector3d x = proj * Eigen::Vector4d(p[0], p[1], p[2], 1.0);
    // Range-checked as doubles: lround of NaN or of a huge value is no pixel,
    // and a depth beyond float's range would become inf.
    if (!x.allFinite() || !(x.z() > 0) || x.z() > 1e30) continue;
    const double uf = x.x() / x.z(), vf = x.y() / x.z();
    if (!(uf > -0.5 && uf < size.width - 0.5 && vf > -0.5 && vf < size.height - 0.5)) continue;
    const int u = static_cast<int>(std::lround(uf));
    const int v = static_cast<int>(std::lround(vf));
    if (u < 0 || v < 0 || u >= size.width || v >= size.height) continue;
    float& d = depth.at<float>(v, u);
    const float z = static_cast<float>(x.z());
    if (d == 0 || z < d) d = z;  // nearest wins
  }
  return depth;
}

RgbdFrame ReadKittiFrame(const std::string& image_png, const std::string& velodyne_bin,
                         const std::string& calib_txt) {
  RgbdFrame frame;
  frame.rgb = ReadRgb(image_png);
  const KittiCalibration calib = ReadKittiCalibration(calib_txt);
  frame.camera = KittiCamera2(calib, frame.rgb.size());
  CheckIntrinsics(frame.camera, calib_txt + ": P2");
  frame.sparse_depth =
      ProjectLidarToCamera2(ReadVelodyneBin(velodyne_bin), calib, frame.rgb.size());
  frame.name = readers::Stem(image_png);
  return frame;
}

namespace readers {

bool LooksLikeKitti(const std::string& dir) {
  return IsDirectory(JoinPath(dir, "image_2")) && IsDirectory(JoinPath(dir, "velodyne"));
}

std::unique_ptr<RgbdSequence> OpenKitti(const std::string& dir, const SequenceOptions& o) {
  const std::string image_dir = JoinPath(dir, "image_2");
  const std::string velo_dir = JoinPath(dir, "velodyne");
  const std::string calib_dir = JoinPath(dir, "calib");
  const std::string calib_file = JoinPath(dir, "calib.txt");  // odometry layout
  if (!IsDirectory(image_dir)) ThrowFileError(image_dir, "missing (KITTI layout)");
  if (!IsDirectory(velo_dir)) ThrowFileError(velo_dir, "missing (KITTI layout)");
  const bool per_frame_calib = IsDirectory(calib_dir);
  if (!per_frame_calib && !FileExists(calib_file)) {
    ThrowFileError(dir, "KITTI layout needs calib/<n>.txt per frame or calib.txt");
  }
  std::vector<FrameEntry> entries;
  for (const std::string& n : ListDirectory(image_dir)) {
    if (Extension(n) != ".png") continue;
    FrameEntry e;
    e.name = Stem(n);
    e.rgb_path = JoinPath(image_dir, n);
    e.depth_path = JoinPath(velo_dir, e.name + ".bin");
    e.aux_path = per_frame_calib ? JoinPath(calib_dir, e.name + ".txt") : calib_file;
    if (!FileExists(e.depth_path)) ThrowFileError(e.depth_path, "missing velodyne scan");
    if (!FileExists(e.aux_path)) ThrowFileError(e.aux_path, "missing calibration");
    entries.push_back(e);
  }
  if (entries.empty()) ThrowFileError(image_dir, "no .png images");
  // times.txt (odometry) gives seconds per frame; otherwise KITTI's 10 Hz.
  const std::string times = JoinPath(dir, "times.txt");
  if (FileExists(times)) {
    const auto lines = ReadDataLines(times);
    if (lines.size() < entries.size()) {
      ThrowFileError(times, "has " + std::to_string(lines.size()) + " lines for " +
                                std::to_string(entries.size()) + " images");
    }
    for (size_t i = 0; i < entries.size(); ++i) {
      try {
        entries[i].timestamp = std::stod(lines[i].second);
      } catch (const std::exception&) {
        ThrowFileError(times, "not a time stamp: '" + lines[i].second + "'", lines[i].first);
      }
    }
  } else {
    for (size_t i = 0; i < entries.size(); ++i) entries[i].timestamp = i * 0.1;
  }
  SequenceDescription d;
  d.format = "kitti";
  d.name = FolderName(dir);
  d.has_depth = false;  // sparse LiDAR depth only, in RgbdFrame::sparse_depth
  d.camera = KittiCamera2(ReadKittiCalibration(entries.front().aux_path),
                          ReadImageSize(entries.front().rgb_path));
  d.camera_source = per_frame_calib
                        ? "P2 of calib/<n>.txt, per frame (image sizes vary; shown: frame 0)"
                        : "P2 of calib.txt";
  if (o.camera) {
    d.camera = ResolveOverride(*o.camera, {d.camera.width(), d.camera.height()});
    d.camera_source = "given by the caller";
  }
  auto decode = [](const FrameEntry& e, RgbdFrame* f) {
    *f = ReadKittiFrame(e.rgb_path, e.depth_path, e.aux_path);
  };
  return std::make_unique<EntrySequence>(std::move(d), std::move(entries), decode, o.camera);
}

}  // namespace readers
}  // namespace s2d
