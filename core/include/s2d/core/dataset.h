#pragma once
// One interface for every RGB-D dataset layout. Frames are loaded lazily from
// disk by Frame(i); opening a sequence validates its index files up front.
#include <memory>
#include <optional>
#include <string>

#include "s2d/core/camera.h"
#include "s2d/core/rgbd_frame.h"

namespace s2d {

class RgbdSequence {
 public:
  virtual ~RgbdSequence() = default;
  // "tum", "frame", "nyu_raw", "nyu_h5", "kitti", "color_depth", "images" (docs/datasets.md)
  virtual std::string Format() const = 0;
  virtual std::string Name() const = 0;    // folder name
  virtual size_t size() const = 0;
  // Loads frame i. Throws s2d::Error naming the file on unreadable / bad data.
  virtual RgbdFrame Frame(size_t i) const = 0;
  virtual PinholeCamera Camera() const = 0;  // of frame 0; KITTI frames carry their own
  // Where Camera() came from, e.g. "intrinsics.txt", "TUM fr1 (folder name)", "guess".
  virtual std::string CameraSource() const { return ""; }
  virtual bool HasGroundTruthPoses() const = 0;
  virtual bool HasDepth() const = 0;
};

struct SequenceOptions {
  // Format name to force instead of detecting it from the folder ("" = detect).
  std::string format;
  // Intrinsics that override the dataset's; width/height 0 = take them from
  // the images.
  std::optional<PinholeCamera> camera;
};

// Detects the layout of `path` (see README, "Datasets"). Throws if none matches.
std::string DetectSequenceFormat(const std::string& path);
// Opens `path` with the detected (or forced) format. Throws s2d::Error naming
// the path and the problem for missing folders, empty sequences, bad index files.
std::unique_ptr<RgbdSequence> OpenSequence(const std::string& path,
                                           const SequenceOptions& options = {});

}  // namespace s2d
