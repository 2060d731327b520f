#include "augmentation.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "s2d/core/config.h"
#include "s2d/core/error.h"

namespace s2d {

void AugmentConfig::Check() const {
  CheckField(scale_min >= 1 && scale_min <= scale_max, "train.augment", "scale_min", scale_min,
             "must be >= 1 and <= scale_max (a scale < 1 would leave the crop partly empty)");
  CheckField(scale_max <= 4, "train.augment", "scale_max", scale_max, "must be <= 4");
  CheckField(rotation_deg >= 0 && rotation_deg <= 45, "train.augment", "rotation_deg",
             rotation_deg, "must be in [0, 45]");
  CheckField(jitter_min > 0 && jitter_min <= jitter_max, "train.augment", "jitter_min",
             jitter_min, "must be > 0 and <= jitter_max");
  CheckField(flip_probability >= 0 && flip_probability <= 1, "train.augment",
             "flip_probability", flip_probability, "must be in [0, 1]");
}

namespace train {

AugmentParams DrawAugmentParams(const AugmentConfig& config, std::mt19937_64& rng) {
  AugmentParams p;
  if (!config.enabled) return p;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  // Draw every value unconditionally so the stream does not depend on the config.
  const double u_scale = unit(rng), u_rot = unit(rng), u_flip = unit(rng);
  const double u_b = unit(rng), u_c = unit(rng), u_s = unit(rng);
  p.scale = config.scale_min + (config.scale_max - config.scale_min) * u_scale;
  p.rotation_deg = config.rotation_deg * (2 * u_rot - 1);
  p.flip = u_flip < config.flip_probability;
  const double span = config.jitter_max - config.jitter_min;
  p.brightness = config.jitter_min + span * u_b;
  p.contrast = config.jitter_min + span * u_c;
  p.saturation = config.jitter_min + span * u_s;
  return p;
}

cv::Matx23d AugmentTransform(cv::Size source_size, const AugmentParams& params,
                             int resize_height, cv::Size crop_size) {
  const double base = static_cast<double>(resize_height) / source_size.height;
  const double k = base * params.scale;
  // Size of the resized (and scaled) image before the crop, as cv::resize would make it.
  const double scaled_w = std::round(source_size.width * base) * params.scale;
  const double scaled_h = std::round(source_size.height * base) * params.scale;
  // Half-pixel convention: continuous coordinate x + 0.5 scales by k.
  const double src_cx = source_size.width / 2.0 - 0.5, src_cy = source_size.height / 2.0 - 0.5;
  const double dst_cx = scaled_w / 2.0 - 0.5, dst_cy = scaled_h / 2.0 - 0.5;
  const double x0 = std::floor((scaled_w - crop_size.width) / 2.0);
  const double y0 = std::floor((scaled_h - crop_size.height) / 2.0);
  const double a = params.rotation_deg * M_PI / 180.0;
  // Image y points down, so a counter-clockwise rotation on screen is R(-a).
  const double c = std::cos(a) * k, s = std::sin(a) * k;
  // q = [c s; -s c] (p - src_c) + dst_c - (x0, y0)
  cv::Matx23d m(c, s, 0, -s, c, 0);
  m(0, 2) = dst_cx - x0 - (c * src_cx + s * src_cy);
  m(1, 2) = dst_cy - y0 - (-s * src_cx + c * src_cy);
  if (params.flip) {
    // x -> (crop_w - 1) - x
    for (int j = 0; j < 3; ++j) m(0, j) = -m(0, j);
    m(0, 2) += crop_size.width - 1;
  }
  return m;
}

cv::Mat ColorJitter(const cv::Mat& rgb, double brightness, double contrast, double saturation) {
  cv::Mat f;
  rgb.convertTo(f, CV_32FC3, brightness);
  cv::Mat grey;
  cv::cvtColor(f, grey, cv::COLOR_RGB2GRAY);
  const double mean_grey = cv::mean(grey)[0];
  f = (f - cv::Scalar::all(mean_grey)) * contrast + cv::Scalar::all(mean_grey);
  cv::cvtColor(f, grey, cv::COLOR_RGB2GRAY);
  cv::Mat grey3;
  cv::cvtColor(grey, grey3, cv::COLOR_GRAY2RGB);
  f = grey3 + (f - grey3) * saturation;
  cv::Mat out;
  f.convertTo(out, CV_8UC3);  // saturating cast clamps to [0, 255]
  return out;
}

void AugmentAndCrop(const cv::Mat& rgb, const cv::Mat& depth, const AugmentParams& params,
                    int resize_height, cv::Size crop_size, cv::Mat* rgb_out, cv::Mat* depth_out) {
  const cv::Size size = !rgb.empty() ? rgb.size() : depth.size();
  if (size.area() == 0) throw Error("AugmentAndCrop: empty frame");
  if (!rgb.empty() && !depth.empty() && rgb.size() != depth.size())
    throw Error("AugmentAndCrop: rgb and depth sizes differ");
  const double base = static_cast<double>(resize_height) / size.height;
  if (std::round(size.width * base) < crop_size.width || resize_height < crop_size.height) {
    throw Error("AugmentAndCrop: a " + std::to_string(size.width) + "x" +
                std::to_string(size.height) + " frame resized to height " +
                std::to_string(resize_height) + " is smaller than the " +
                std::to_string(crop_size.width) + "x" + std::to_string(crop_size.height) +
                " crop");
  }
  const cv::Matx23d m = AugmentTransform(size, params, resize_height, crop_size);
  const bool identity_geometry =
      params.scale == 1 && params.rotation_deg == 0 && !params.flip;
  if (rgb_out) {
    if (rgb.empty()) {
      *rgb_out = cv::Mat();
    } else {
      cv::Mat warped;
      // Downsizing RGB by more than 2x aliases with bilinear: area-resize first.
      if (base < 0.5 && identity_geometry) {
        cv::Mat resized;
        cv::resize(rgb, resized, cv::Size(static_cast<int>(std::round(size.width * base)),
                                          resize_height), 0, 0, cv::INTER_AREA);
        const int x0 = (resized.cols - crop_size.width) / 2;
        const int y0 = (resized.rows - crop_size.height) / 2;
        warped = resized(cv::Rect(x0, y0, crop_size.width, crop_size.height)).clone();
      } else {
        cv::warpAffine(rgb, warped, cv::Mat(m), crop_size, cv::INTER_LINEAR,
                       cv::BORDER_CONSTANT, cv::Scalar::all(0));
      }
      if (params.brightness != 1 || params.contrast != 1 || params.saturation != 1)
        warped = ColorJitter(warped, params.brightness, params.contrast, params.saturation);
      *rgb_out = warped;
    }
  }
  if (depth_out) {
    if (depth.empty()) {
      *depth_out = cv::Mat();
    } else {
      cv::Mat warped;
      cv::warpAffine(depth, warped, cv::Mat(m), crop_size, cv::INTER_NEAREST,
                     cv::BORDER_CONSTANT, cv::Scalar::all(0));
      if (params.scale != 1) warped *= 1.0 / params.scale;
      *depth_out = warped;
    }
  }
}

}  // namespace train
}  // namespace s2d
