// "frame-%06d" layout (Microsoft 7-Scenes, 3DMatch, tsdf-fusion):
// frame-N.color.{png,jpg}, frame-N.depth.png (mm; 0 and 65535 invalid),
// frame-N.pose.txt (4x4 camera-to-world), intrinsics in a 3x3 file.
#include <map>

#include "readers/readers.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/frame_readers.h"
#include "s2d/core/image_io.h"
#include "s2d/core/pose.h"

namespace s2d::readers {
namespace {

constexpr double kFrameRateHz = 30;  // nominal; the layout stores no time stamps

// frame-000015.color.png -> 15; -1 if the name is not a colour frame.
int ColorFrameNumber(const std::string& name) {
  if (!HasPrefix(name, "frame-") || name.size() < 6 + 6 + 10) return -1;
  const std::string digits = name.substr(6, 6);
  for (char c : digits) {
    if (c < '0' || c > '9') return -1;
  }
  const std::string rest = name.substr(12);
  if (rest != ".color.png" && rest != ".color.jpg") return -1;
  return std::stoi(digits);
}

std::string FramePrefix(const std::string& dir, int number) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "frame-%06d", number);
  return JoinPath(dir, buf);
}

}  // namespace

bool LooksLikeFrameLayout(const std::string& dir) {
  for (const std::string& name : ListDirectory(dir)) {
    if (ColorFrameNumber(name) >= 0) return true;
  }
  return false;
}

std::unique_ptr<RgbdSequence> OpenFrameLayout(const std::string& dir, const SequenceOptions& o) {
  std::map<int, std::string> colors;
  for (const std::string& name : ListDirectory(dir)) {
    const int n = ColorFrameNumber(name);
    if (n < 0) continue;
    if (colors.count(n)) {
      ThrowFileError(JoinPath(dir, name),
                     "frame " + std::to_string(n) + " has both a .png and a .jpg colour image");
    }
    colors[n] = JoinPath(dir, name);
  }
  if (colors.empty()) ThrowFileError(dir, "no frame-%06d.color.{png,jpg} images");

  // Depth and poses must exist for every frame or for none (a half-posed
  // sequence is a broken copy, not a sequence without ground truth).
  size_t with_depth = 0, with_pose = 0;
  for (const auto& [n, path] : colors) {
    with_depth += FileExists(FramePrefix(dir, n) + ".depth.png");
    with_pose += FileExists(FramePrefix(dir, n) + ".pose.txt");
  }
  for (const auto& [n, path] : colors) {
    const std::string depth = FramePrefix(dir, n) + ".depth.png";
    const std::string pose = FramePrefix(dir, n) + ".pose.txt";
    if (with_depth > 0 && !FileExists(depth)) ThrowFileError(depth, "missing depth image");
    if (with_pose > 0 && !FileExists(pose)) ThrowFileError(pose, "missing pose file");
  }

  std::vector<FrameEntry> entries;
  for (const auto& [n, path] : colors) {
    FrameEntry e;
    e.timestamp = n / kFrameRateHz;
    e.name = Stem(Stem(path));  // frame-000015
    e.rgb_path = path;
    if (with_depth > 0) e.depth_path = FramePrefix(dir, n) + ".depth.png";
    if (with_pose > 0) e.world_from_cam = ReadMatrix4x4File(FramePrefix(dir, n) + ".pose.txt");
    entries.push_back(e);
  }

  SequenceDescription d;
  d.format = "frame";
  d.name = FolderName(dir);
  d.has_depth = with_depth > 0;
  d.has_ground_truth = with_pose > 0;
  const cv::Size size = ReadImageSize(entries.front().rgb_path);
  if (!CameraFromCallerOrIntrinsicsFile(o, dir, size, &d)) {
    std::string k_file;
    for (const char* name : {"camera-intrinsics.txt", "intrinsics.K.txt"}) {
      if (FileExists(JoinPath(dir, name))) {
        k_file = name;
        break;
      }
    }
    if (k_file.empty()) {
      ThrowFileError(dir,
                     "frame layout without intrinsics: add camera-intrinsics.txt or "
                     "intrinsics.K.txt (3x3 K) or intrinsics.txt, or give the camera "
                     "(--camera fx,fy,cx,cy)");
    }
    const Eigen::Matrix3d k = ReadMatrix3x3File(JoinPath(dir, k_file));
    d.camera = PinholeCamera(k(0, 0), k(1, 1), k(0, 2), k(1, 2), size.width, size.height);
    d.camera_source = k_file;
  }
  const PinholeCamera camera = d.camera;
  auto decode = [camera](const FrameEntry& e, RgbdFrame* f) {
    f->rgb = ReadRgb(e.rgb_path);
    CheckSameSize(f->rgb, {camera.width(), camera.height()}, e.rgb_path, "colour image");
    if (!e.depth_path.empty()) f->depth = ReadDepth16(e.depth_path, 1000, 65535, f->rgb.size());
    f->camera = camera;
  };
  return std::make_unique<EntrySequence>(std::move(d), std::move(entries), decode, std::nullopt);
}

}  // namespace s2d::readers
