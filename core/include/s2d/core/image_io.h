#pragma once
// Image files: every reader checks and throws s2d::Error naming the file.
#include <opencv2/core.hpp>
#include <optional>
#include <string>

namespace s2d {

// What an image file's header says, read without decoding.
struct ImageHeader {
  int width = 0, height = 0;
  int channels = 0;   // PNG, PGM/PPM, BMP, JPEG, TIFF (0 = not stated)
  int bit_depth = 0;  // bits per sample: PNG, PGM/PPM, JPEG, TIFF (0 = not stated)
};
// The header of a PNG, JPEG, BMP, PGM/PPM or TIFF file; nullopt for another
// format (left to OpenCV). Throws naming the file for a header that is
// malformed, claims a frame outside CheckFrameSize (s2d/core/limits.h), or
// claims more raw samples than the file holds (PGM/PPM, 24/32-bit BMP,
// uncompressed TIFF); a JPEG without its end marker is truncated.
std::optional<ImageHeader> CheckImageFile(const std::string& path);
// cv::imread after CheckImageFile; OpenCV's own errors come back naming the
// file, and the decoded size passes CheckFrameSize. Throws for an empty result.
cv::Mat ReadImageFile(const std::string& path, int imread_flags, const std::string& what);

// Reads a colour image as CV_8UC3 in RGB order.
cv::Mat ReadRgb(const std::string& path);
// Writes CV_8UC3 RGB atomically (format from the extension).
void WriteRgb(const std::string& path, const cv::Mat& rgb);
// Reads a 16-bit single-channel depth PNG/PGM and returns CV_32F metres: value /
// units_per_metre (finite, > 0). Values listed in `invalid` become 0. Checks the
// expected size when given. Colour or 8-bit files are an error (not converted).
cv::Mat ReadDepth16(const std::string& path, double units_per_metre, int invalid_value = -1,
                    cv::Size expected_size = {});
// Writes CV_32F metres as a 16-bit PNG (value * units_per_metre, rounded; out of range -> 0),
// atomically.
void WriteDepth16(const std::string& path, const cv::Mat& depth_m, double units_per_metre);
// Colour map for depth previews (turbo), invalid (0) pixels black. max_m <= 0: use the
// 99th percentile of valid pixels.
cv::Mat ColorizeDepth(const cv::Mat& depth_m, double min_m = 0, double max_m = 0);
// Writes an 8-bit BGR/RGB/grey preview image atomically (`rgb_order`: channel order of image).
void WriteImage(const std::string& path, const cv::Mat& image, bool rgb_order = true);

}  // namespace s2d
