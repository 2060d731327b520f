#pragma once
// One interface for every RGB-D dataset layout. Frames are loaded lazily from
// disk by Frame(i); opening a sequence validates its index files up front.
#include <Eigen/Geometry>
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

// Depth images taken by a camera of their own, not registered to the colour
// images (e.g. Microsoft 7-Scenes, whose intrinsics file is the depth
// camera's). scripts/rgbd_edge_alignment.py estimates both from the images.
struct DepthRegistration {
  PinholeCamera depth_camera;  // of the depth images; width/height 0 = the images'
  // The colour camera's pose in the depth camera's frame.
  Eigen::Isometry3d depth_from_colour = Eigen::Isometry3d::Identity();
};

struct SequenceOptions {
  // Format name to force instead of detecting it from the folder ("" = detect).
  std::string format;
  // Intrinsics that override the dataset's; width/height 0 = take them from
  // the images. With depth_registration: the colour camera's.
  std::optional<PinholeCamera> camera;
  // Set: every frame's depth is projected into the colour camera (nearest
  // point wins), and ground-truth poses, the depth camera's, move to the
  // colour camera (world_from_depth * depth_from_colour).
  std::optional<DepthRegistration> depth_registration;
};

// The text forms of a camera and a registration, as s2d's options and config
// fields write them. Each throws s2d::Error naming `what` (the option or the
// field), the text and the problem.
// "fx,fy,cx,cy[,k1,k2,p1,p2[,k3]]" (OpenCV's distortion): width/height 0, the images'.
PinholeCamera ParseCamera(const std::string& text, const std::string& what = "--camera");
// "fx,fy,cx,cy,x,y,z": the depth images' intrinsics and where the colour camera
// sits in the depth camera's frame (metres; no rotation).
DepthRegistration ParseDepthRegistration(const std::string& text,
                                         const std::string& what = "--register-depth");

// Detects the layout of `path` (see README, "Datasets"). Throws if none matches.
std::string DetectSequenceFormat(const std::string& path);
// Opens `path` with the detected (or forced) format. Throws s2d::Error naming
// the path and the problem for missing folders, empty sequences, bad index files.
// A path may end in a frame range, Python-slice style: `folder[first:end]` or
// `folder[first:end:step]` (end exclusive; either bound may be left out, e.g.
// `kitchen_sequence[400:]`). Frame i of the result is frame first + i * step of
// the folder, so train/test splits and sub-sampling need no copies of the data.
std::unique_ptr<RgbdSequence> OpenSequence(const std::string& path,
                                           const SequenceOptions& options = {});

// A frame range parsed from the end of a sequence path (see OpenSequence).
struct FrameRange {
  size_t first = 0;
  size_t end = 0;  // exclusive; 0 = to the last frame
  size_t step = 1;
};
// Splits "folder[a:b:s]" into "folder" and the range; a path without a range
// suffix comes back as it is, with has_range false. Throws s2d::Error naming
// the path for a malformed range (step 0, end <= first, not a number).
std::string SplitFrameRange(const std::string& path, FrameRange* range, bool* has_range);

}  // namespace s2d
