#pragma once
// Image files: every reader checks and throws s2d::Error naming the file.
#include <string>

#include <opencv2/core.hpp>

namespace s2d {

// Reads a colour image as CV_8UC3 in RGB order.
cv::Mat ReadRgb(const std::string& path);
// Writes CV_8UC3 RGB atomically (format from the extension).
void WriteRgb(const std::string& path, const cv::Mat& rgb);
// Reads a 16-bit depth PNG/PGM and returns CV_32F metres: value / units_per_metre.
// Values listed in `invalid` become 0. Checks the expected size when given.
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
