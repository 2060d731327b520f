#include "s2d/core/image_io.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "s2d/core/error.h"
#include "s2d/core/file_util.h"

namespace s2d {

cv::Mat ReadRgb(const std::string& path) {
  if (!FileExists(path)) ThrowFileError(path, "colour image does not exist");
  cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
  if (bgr.empty()) ThrowFileError(path, "cannot decode colour image (truncated or not an image)");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

void WriteImage(const std::string& path, const cv::Mat& image, bool rgb_order) {
  cv::Mat out = image;
  if (rgb_order && image.channels() == 3) cv::cvtColor(image, out, cv::COLOR_RGB2BGR);
  AtomicWrite(path, [&](const std::string& tmp) {
    if (!cv::imwrite(tmp, out)) ThrowFileError(tmp, "cannot write image");
  });
}

void WriteRgb(const std::string& path, const cv::Mat& rgb) { WriteImage(path, rgb, true); }

cv::Mat ReadDepth16(const std::string& path, double units_per_metre, int invalid_value,
                    cv::Size expected_size) {
  if (!FileExists(path)) ThrowFileError(path, "depth image does not exist");
  cv::Mat raw = cv::imread(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE);
  if (raw.empty()) ThrowFileError(path, "cannot decode depth image (truncated or not an image)");
  if (raw.type() != CV_16UC1) ThrowFileError(path, "depth image is not 16-bit single channel");
  if (expected_size.area() > 0 && raw.size() != expected_size) {
    ThrowFileError(path, "depth image is " + std::to_string(raw.cols) + "x" +
                             std::to_string(raw.rows) + ", expected " +
                             std::to_string(expected_size.width) + "x" +
                             std::to_string(expected_size.height));
  }
  cv::Mat depth(raw.size(), CV_32F);
  for (int r = 0; r < raw.rows; ++r) {
    const uint16_t* in = raw.ptr<uint16_t>(r);
    float* out = depth.ptr<float>(r);
    for (int c = 0; c < raw.cols; ++c) {
      out[c] = (in[c] == 0 || in[c] == invalid_value)
                   ? 0.f
                   : static_cast<float>(in[c] / units_per_metre);
    }
  }
  return depth;
}

void WriteDepth16(const std::string& path, const cv::Mat& depth_m, double units_per_metre) {
  Require(depth_m.type() == CV_32F, "WriteDepth16: depth must be CV_32F (" + path + ")");
  cv::Mat raw(depth_m.size(), CV_16U);
  for (int r = 0; r < depth_m.rows; ++r) {
    const float* in = depth_m.ptr<float>(r);
    uint16_t* out = raw.ptr<uint16_t>(r);
    for (int c = 0; c < depth_m.cols; ++c) {
      const double v = std::round(in[c] * units_per_metre);
      out[c] = (std::isfinite(v) && v > 0 && v < 65535) ? static_cast<uint16_t>(v) : 0;
    }
  }
  AtomicWrite(path, [&](const std::string& tmp) {
    if (!cv::imwrite(tmp, raw)) ThrowFileError(tmp, "cannot write depth image");
  });
}

cv::Mat ColorizeDepth(const cv::Mat& depth_m, double min_m, double max_m) {
  CV_Assert(depth_m.type() == CV_32F);
  if (max_m <= 0) {
    std::vector<float> valid;
    for (int r = 0; r < depth_m.rows; ++r) {
      const float* p = depth_m.ptr<float>(r);
      for (int c = 0; c < depth_m.cols; ++c)
        if (p[c] > 0 && std::isfinite(p[c])) valid.push_back(p[c]);
    }
    if (valid.empty()) {
      max_m = 1;
    } else {
      const size_t k = std::min(valid.size() - 1, static_cast<size_t>(0.99 * valid.size()));
      std::nth_element(valid.begin(), valid.begin() + k, valid.end());
      max_m = std::max<double>(valid[k], min_m + 1e-3);
    }
  }
  cv::Mat scaled(depth_m.size(), CV_8U);
  cv::Mat invalid(depth_m.size(), CV_8U);
  for (int r = 0; r < depth_m.rows; ++r) {
    const float* p = depth_m.ptr<float>(r);
    for (int c = 0; c < depth_m.cols; ++c) {
      const bool ok = p[c] > 0 && std::isfinite(p[c]);
      invalid.at<uint8_t>(r, c) = ok ? 0 : 255;
      // Near = warm (red), far = cold (blue), as the paper's figures.
      const double t = ok ? (p[c] - min_m) / (max_m - min_m) : 0;
      scaled.at<uint8_t>(r, c) = cv::saturate_cast<uint8_t>(255 * (1 - std::clamp(t, 0.0, 1.0)));
    }
  }
  cv::Mat bgr, rgb;
  cv::applyColorMap(scaled, bgr, cv::COLORMAP_TURBO);
  bgr.setTo(cv::Scalar::all(0), invalid);
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

}  // namespace s2d
