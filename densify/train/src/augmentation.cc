#include "augmentation.h"

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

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

void SensorEffectsConfig::Check() const {
  const char* c = "train.sensor_effects";
  CheckField(probability >= 0 && probability <= 1, c, "probability", probability,
             "must be in [0, 1]");
  CheckField(motion_blur_max_px >= 0 && motion_blur_max_px <= 50, c, "motion_blur_max_px",
             motion_blur_max_px, "must be in [0, 50] px");
  CheckField(jpeg_quality_min == 0 || (jpeg_quality_min >= 5 && jpeg_quality_min <= 95), c,
             "jpeg_quality_min", jpeg_quality_min, "must be 0 (off) or in [5, 95]");
  CheckField(vignetting_max >= 0 && vignetting_max < 1, c, "vignetting_max", vignetting_max,
             "must be in [0, 1)");
  CheckField(misregistration_max_px >= 0 && misregistration_max_px <= 20, c,
             "misregistration_max_px", misregistration_max_px, "must be in [0, 20] px");
  CheckField(dark_hole_intensity >= 0 && dark_hole_intensity <= 255, c, "dark_hole_intensity",
             dark_hole_intensity, "must be in [0, 255]");
}

namespace train {

void ApplySensorEffects(const SensorEffectsConfig& config, std::mt19937_64& rng, cv::Mat* rgb,
                        cv::Mat* depth) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  // Every value is drawn whatever the config, so one effect's setting does not
  // change the others' draws.
  const bool apply = unit(rng) < config.probability;
  const double blur_px = config.motion_blur_max_px * unit(rng), blur_angle = M_PI * unit(rng);
  const int quality =
      config.jpeg_quality_min + static_cast<int>((96 - config.jpeg_quality_min) * unit(rng));
  const double vignetting = config.vignetting_max * unit(rng);
  const int shift_range = 2 * config.misregistration_max_px + 1;
  const int dx = static_cast<int>(shift_range * unit(rng)) - config.misregistration_max_px;
  const int dy = static_cast<int>(shift_range * unit(rng)) - config.misregistration_max_px;
  if (!apply) return;
  cv::Mat& d = *depth;
  if (!d.empty() && config.dark_hole_intensity > 0 && !rgb->empty()) {
    // The projector's pattern is lost on dark (and specular) surfaces.
    for (int y = 0; y < d.rows; ++y) {
      const cv::Vec3b* c = rgb->ptr<cv::Vec3b>(y);
      float* z = d.ptr<float>(y);
      for (int x = 0; x < d.cols; ++x) {
        if (c[x][0] < config.dark_hole_intensity && c[x][1] < config.dark_hole_intensity &&
            c[x][2] < config.dark_hole_intensity)
          z[x] = 0;
      }
    }
  }
  if (!d.empty() && config.depth_quantisation) {
    // Kinect v1 measures disparity in 1/8 px: depth steps grow with z^2
    // (about 1.1 cm at 2 m at 640 px).
    const double fb = 585.0 * 0.075 * d.cols / 640.0;  // focal (px) x baseline (m)
    for (int y = 0; y < d.rows; ++y) {
      float* z = d.ptr<float>(y);
      for (int x = 0; x < d.cols; ++x) {
        if (z[x] <= 0) continue;
        const double disparity = std::round(8.0 * fb / z[x]) / 8.0;
        z[x] = disparity > 0 ? static_cast<float>(fb / disparity) : 0.f;
      }
    }
  }
  if (!d.empty() && (dx != 0 || dy != 0)) {
    // Colour and depth cameras apart and not registered: depth off by a few px.
    const cv::Matx23d shift(1, 0, dx, 0, 1, dy);
    cv::Mat moved;
    cv::warpAffine(d, moved, shift, d.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
    d = moved;
  }
  if (rgb->empty()) return;
  if (vignetting > 0) {
    const double cx = 0.5 * (rgb->cols - 1), cy = 0.5 * (rgb->rows - 1);
    const double r2_corner = cx * cx + cy * cy;
    for (int y = 0; y < rgb->rows; ++y) {
      cv::Vec3b* c = rgb->ptr<cv::Vec3b>(y);
      for (int x = 0; x < rgb->cols; ++x) {
        const double gain =
            1 - vignetting * ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / r2_corner;
        for (int k = 0; k < 3; ++k) c[x][k] = cv::saturate_cast<uchar>(c[x][k] * gain);
      }
    }
  }
  if (blur_px >= 1) {
    // A hand-held camera's motion smears the image along one direction.
    const int size = 2 * static_cast<int>(std::ceil(0.5 * blur_px)) + 1;
    cv::Mat kernel = cv::Mat::zeros(size, size, CV_32F);
    const cv::Point2d centre(0.5 * (size - 1), 0.5 * (size - 1));
    const cv::Point2d half(0.5 * blur_px * std::cos(blur_angle),
                           0.5 * blur_px * std::sin(blur_angle));
    cv::line(kernel, centre - half, centre + half, cv::Scalar(1), 1, cv::LINE_AA);
    kernel /= cv::sum(kernel)[0];
    cv::filter2D(*rgb, *rgb, -1, kernel, cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
  }
  if (config.jpeg_quality_min > 0) {
    std::vector<uchar> bytes;
    cv::imencode(".jpg", *rgb, bytes, {cv::IMWRITE_JPEG_QUALITY, quality});
    *rgb = cv::imdecode(bytes, cv::IMREAD_COLOR);
  }
}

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
