// TUM RGB-D layout (also ICL-NUIM in TUM layout and `s2d synth` output):
// rgb.txt, depth.txt ("timestamp file" lines), optional groundtruth.txt, depth
// PNGs in 1/5000 m.
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "readers/readers.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/frame_readers.h"
#include "s2d/core/image_io.h"
#include "s2d/core/metrics.h"
#include "s2d/core/pose.h"

namespace s2d::readers {
namespace {

constexpr double kTumDepthUnitsPerMetre = 5000;
constexpr double kTumMaxDt = 0.02;  // s, as TUM's associate.py

struct Stamped {
  double timestamp;
  std::string file;
};

std::vector<Stamped> ReadFileList(const std::string& path) {
  std::vector<Stamped> list;
  for (const auto& [number, line] : ReadDataLines(path)) {
    std::istringstream s(line);
    Stamped e;
    if (!(s >> e.timestamp >> e.file) || !std::isfinite(e.timestamp)) {
      ThrowFileError(path, "expected 'timestamp filename', got '" + line + "'", number);
    }
    list.push_back(e);
  }
  if (list.empty()) ThrowFileError(path, "lists no images");
  return list;
}

Trajectory AsTrajectory(const std::vector<Stamped>& list) {
  Trajectory t;
  for (const Stamped& e : list) t.push_back({e.timestamp, Eigen::Isometry3d::Identity()});
  return t;
}

// Chooses the intrinsics: intrinsics.txt, else by folder name, else TUM's default.
PinholeCamera ChooseCamera(const std::string& dir, std::string* source) {
  const std::string file = JoinPath(dir, "intrinsics.txt");
  if (FileExists(file)) {
    *source = "intrinsics.txt";
    return ReadIntrinsicsFile(file);
  }
  const std::string name = ToLower(FolderName(dir));
  for (int fr = 1; fr <= 3; ++fr) {
    if (name.find("freiburg" + std::to_string(fr)) != std::string::npos ||
        name.find("fr" + std::to_string(fr) + "_") != std::string::npos) {
      *source = "TUM fr" + std::to_string(fr) + " calibration (from the folder name)";
      return TumCamera(fr);
    }
  }
  if (name.find("icl") != std::string::npos || name.find("living_room") != std::string::npos ||
      name.find("office") != std::string::npos) {
    *source = "ICL-NUIM (from the folder name)";
    return IclNuimCamera();
  }
  *source = "TUM default 525/525/319.5/239.5 (no intrinsics.txt, folder name not recognised)";
  return TumCamera(0);
}

}  // namespace

bool LooksLikeTum(const std::string& dir) { return FileExists(JoinPath(dir, "rgb.txt")); }

std::unique_ptr<RgbdSequence> OpenTum(const std::string& dir, const SequenceOptions& o) {
  const std::string rgb_txt = JoinPath(dir, "rgb.txt");
  const std::string depth_txt = JoinPath(dir, "depth.txt");
  const std::string gt_txt = JoinPath(dir, "groundtruth.txt");
  if (!FileExists(rgb_txt)) ThrowFileError(rgb_txt, "missing (TUM layout needs rgb.txt)");
  const std::vector<Stamped> rgb = ReadFileList(rgb_txt);
  const bool has_depth = FileExists(depth_txt);

  std::vector<FrameEntry> entries;
  if (has_depth) {
    const std::vector<Stamped> depth = ReadFileList(depth_txt);
    const auto pairs = AssociateByTimestamp(AsTrajectory(rgb), AsTrajectory(depth), kTumMaxDt);
    if (pairs.empty()) {
      ThrowFileError(depth_txt, "no depth image within " + std::to_string(kTumMaxDt) +
                                    " s of any image in rgb.txt");
    }
    for (const auto& [i, j] : pairs) {
      FrameEntry e;
      e.timestamp = rgb[i].timestamp;
      e.rgb_path = JoinPath(dir, rgb[i].file);
      e.depth_path = JoinPath(dir, depth[j].file);
      entries.push_back(e);
    }
  } else {
    for (const Stamped& s : rgb) {
      FrameEntry e;
      e.timestamp = s.timestamp;
      e.rgb_path = JoinPath(dir, s.file);
      entries.push_back(e);
    }
  }
  for (FrameEntry& e : entries) e.name = Stem(e.rgb_path);

  bool has_gt = false;
  if (FileExists(gt_txt)) {
    const Trajectory gt = ReadTumTrajectory(gt_txt);
    Trajectory frames;
    for (const FrameEntry& e : entries) frames.push_back({e.timestamp, {}});
    for (const auto& [g, f] : AssociateByTimestamp(gt, frames, kTumMaxDt)) {
      entries[f].world_from_cam = gt[g].world_from_cam;
      has_gt = true;
    }
  }

  SequenceDescription d;
  d.format = "tum";
  d.name = FolderName(dir);
  d.has_depth = has_depth;
  d.has_ground_truth = has_gt;
  d.camera = ChooseCamera(dir, &d.camera_source);
  if (!FileExists(entries.front().rgb_path)) {
    ThrowFileError(entries.front().rgb_path, "colour image listed in rgb.txt does not exist");
  }
  if (o.camera) {
    d.camera = ResolveOverride(*o.camera, ReadImageSize(entries.front().rgb_path));
    d.camera_source = "given by the caller";
  }
  const PinholeCamera camera = d.camera;
  auto decode = [camera](const FrameEntry& e, RgbdFrame* f) {
    f->rgb = ReadRgb(e.rgb_path);
    CheckSameSize(f->rgb, {camera.width(), camera.height()}, e.rgb_path, "colour image");
    if (!e.depth_path.empty()) {
      f->depth = ReadDepth16(e.depth_path, kTumDepthUnitsPerMetre, -1, f->rgb.size());
    }
    f->camera = camera;
  };
  return std::make_unique<EntrySequence>(std::move(d), std::move(entries), decode, std::nullopt);
}

}  // namespace s2d::readers
