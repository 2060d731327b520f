#pragma once
// One interface for every RGB-D dataset layout. Frames are loaded lazily from
// disk by Frame(i); opening a sequence validates its index files up front.
#include <memory>
#include <string>

#include "s2d/core/camera.h"
#include "s2d/core/rgbd_frame.h"

namespace s2d {

class RgbdSequence {
 public:
  virtual ~RgbdSequence() = default;
  virtual std::string Format() const = 0;  // "tum", "frame", "nyu_raw", "nyu_h5", "kitti", "images"
  virtual std::string Name() const = 0;    // folder name
  virtual size_t size() const = 0;
  // Loads frame i. Throws s2d::Error naming the file on unreadable / bad data.
  virtual RgbdFrame Frame(size_t i) const = 0;
  virtual PinholeCamera Camera() const = 0;
  virtual bool HasGroundTruthPoses() const = 0;
  virtual bool HasDepth() const = 0;
};

struct SequenceOptions {
  // Format name to force instead of detecting it from the folder ("" = detect).
  std::string format;
  // Intrinsics to use when the folder has none (frame layout without intrinsics file).
  PinholeCamera camera;
};

// Detects the layout of `path` (see README, "Datasets"). Throws if none matches.
std::string DetectSequenceFormat(const std::string& path);
// Opens `path` with the detected (or forced) format. Throws s2d::Error naming
// the path and the problem for missing folders, empty sequences, bad index files.
std::unique_ptr<RgbdSequence> OpenSequence(const std::string& path,
                                           const SequenceOptions& options = {});

}  // namespace s2d
