#pragma once
// Internal to s2d::core: one Open<Format>() per dataset layout plus the shared
// sequence implementation they all use. dataset.cc detects and dispatches.
#include <functional>
#include <istream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "s2d/core/dataset.h"

namespace s2d::readers {

// The next header token of a Netpbm (PGM/PPM) file: whitespace and # comments
// skipped, exactly one whitespace character consumed after it, at most 21
// characters (no header field is that long); false at the end of the stream.
// Defined in image_io.cc.
bool PnmHeaderToken(std::istream& in, std::string* token);
// A header field: digits only (std::stoi would take "1P5" as 1); else an error naming path.
int PnmNumber(const std::string& token, const std::string& path);

// One frame of a sequence as found on disk; the meaning of the paths is the
// reader's (e.g. KITTI: rgb = image, depth = velodyne scan, aux = calib file).
struct FrameEntry {
  double timestamp = 0;  // seconds
  std::string name;
  std::string rgb_path, depth_path, aux_path;
  std::optional<Eigen::Isometry3d> world_from_cam;
};

// Loads images of one entry into a frame (rgb, depth, sparse_depth, camera).
using FrameDecoder = std::function<void(const FrameEntry&, RgbdFrame*)>;

struct SequenceDescription {
  std::string format, name, camera_source;
  PinholeCamera camera;
  bool has_depth = true;
  bool has_ground_truth = false;
};

// Generic lazy sequence over entries. Frame(i) runs the decoder, then fills
// timestamp, name and pose from the entry; an override camera replaces the
// decoder's camera.
class EntrySequence : public RgbdSequence {
 public:
  EntrySequence(SequenceDescription description, std::vector<FrameEntry> entries,
                FrameDecoder decoder, std::optional<PinholeCamera> override_camera);
  std::string Format() const override { return d_.format; }
  std::string Name() const override { return d_.name; }
  size_t size() const override { return entries_.size(); }
  RgbdFrame Frame(size_t i) const override;
  PinholeCamera Camera() const override { return d_.camera; }
  std::string CameraSource() const override { return d_.camera_source; }
  bool HasGroundTruthPoses() const override { return d_.has_ground_truth; }
  bool HasDepth() const override { return d_.has_depth; }

 private:
  SequenceDescription d_;
  std::vector<FrameEntry> entries_;
  FrameDecoder decoder_;
  std::optional<PinholeCamera> override_;
};

// ---- helpers ----
std::string FolderName(const std::string& path);  // last path component
std::string ToLower(std::string s);
bool HasPrefix(const std::string& s, const std::string& prefix);
bool HasSuffix(const std::string& s, const std::string& suffix);
std::string Stem(const std::string& file_name);       // "a/b.c.png" -> "b.c"
std::string Extension(const std::string& file_name);  // lower case, with dot
// Non-empty, non-comment lines with their 1-based line numbers.
std::vector<std::pair<int, std::string>> ReadDataLines(const std::string& path);
// Whitespace-separated numbers of `text` (line `line` of `path`); a token that
// is not a whole number throws naming the file, line and token.
std::vector<double> ParseNumbers(const std::string& text, const std::string& path, int line);
// Size of an image (decodes it; throws naming the file).
cv::Size ReadImageSize(const std::string& path);
// The override with width/height filled from `size` when they are 0.
PinholeCamera ResolveOverride(const PinholeCamera& camera, cv::Size size);
// The first two sources of intrinsics every folder layout shares: the caller's
// camera, then the folder's intrinsics.txt. Sets d->camera and d->camera_source
// and returns true when one applies; false leaves the layout's own fallbacks.
bool CameraFromCallerOrIntrinsicsFile(const SequenceOptions& options, const std::string& dir,
                                      cv::Size image_size, SequenceDescription* d);
// Throws naming `path` unless image sizes agree.
void CheckSameSize(const cv::Mat& image, cv::Size expected, const std::string& path,
                   const std::string& what);
// ICL-NUIM and TUM cameras used by several readers.
PinholeCamera TumCamera(int freiburg);  // 1, 2, 3; 0 = TUM default 525
PinholeCamera IclNuimCamera();

// ---- one opener per layout (path is a folder) ----
std::unique_ptr<RgbdSequence> OpenTum(const std::string& dir, const SequenceOptions& o);
std::unique_ptr<RgbdSequence> OpenFrameLayout(const std::string& dir, const SequenceOptions& o);
std::unique_ptr<RgbdSequence> OpenNyuRaw(const std::string& dir, const SequenceOptions& o);
std::unique_ptr<RgbdSequence> OpenNyuH5(const std::string& dir, const SequenceOptions& o);
std::unique_ptr<RgbdSequence> OpenKitti(const std::string& dir, const SequenceOptions& o);
std::unique_ptr<RgbdSequence> OpenColorDepth(const std::string& dir, const SequenceOptions& o);
std::unique_ptr<RgbdSequence> OpenImagePairs(const std::string& dir, const SequenceOptions& o);

// Layout probes used by detection (cheap: directory listings only).
// Depth of one camera seen from another (ProjectDepthIntoCamera), given each
// depth pixel's undistorted normalised ray (PixelRays; row-major).
cv::Mat ProjectDepthAlongRays(const cv::Mat& depth_m, const std::vector<Eigen::Vector2f>& rays,
                              const PinholeCamera& target,
                              const Eigen::Isometry3d& target_from_depth);
std::vector<Eigen::Vector2f> PixelRays(const PinholeCamera& camera);
// SequenceOptions::depth_registration applied to every frame of base.
std::unique_ptr<RgbdSequence> WithRegisteredDepth(std::unique_ptr<RgbdSequence> base,
                                                  const DepthRegistration& registration);

bool LooksLikeTum(const std::string& dir);
bool LooksLikeFrameLayout(const std::string& dir);
bool LooksLikeNyuRaw(const std::string& dir);
bool LooksLikeNyuH5(const std::string& dir);
bool LooksLikeKitti(const std::string& dir);
bool LooksLikeColorDepth(const std::string& dir);
bool LooksLikeImagePairs(const std::string& dir);

}  // namespace s2d::readers
