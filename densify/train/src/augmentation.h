#pragma once
// The paper's training augmentation and the NYU-style resize + centre crop
// (internal, torch-free; tests include it directly).
#include <random>

#include <opencv2/core.hpp>

#include "s2d/densify/training.h"

namespace s2d::train {

// One draw of the augmentation; the identity by default.
struct AugmentParams {
  double scale = 1;         // s: image enlarged by s, depth divided by s
  double rotation_deg = 0;  // counter-clockwise, about the image centre
  bool flip = false;        // horizontal
  double brightness = 1, contrast = 1, saturation = 1;
};

AugmentParams DrawAugmentParams(const AugmentConfig& config, std::mt19937_64& rng);

// rgb CV_8UC3 and depth CV_32F metres of the same size (either may be empty)
// -> crop_size images: the frame is resized so that its height becomes
// resize_height (aspect kept), rotated, scaled by s, centre-cropped and
// flipped, all as one affine warp shared by RGB (bilinear) and depth (nearest,
// so only measured values survive; then divided by s). Pixels that come from
// outside the frame are 0 (invalid depth, black RGB). Colour jitter last.
// Throws s2d::Error when the resized frame is smaller than the crop.
void AugmentAndCrop(const cv::Mat& rgb, const cv::Mat& depth, const AugmentParams& params,
                    int resize_height, cv::Size crop_size, cv::Mat* rgb_out, cv::Mat* depth_out);

// The 2x3 affine map (source pixel -> output pixel) AugmentAndCrop applies.
cv::Matx23d AugmentTransform(cv::Size source_size, const AugmentParams& params,
                             int resize_height, cv::Size crop_size);

// Brightness, contrast (about the mean grey) and saturation (about each
// pixel's grey) factors on CV_8UC3, in that order; clamped to [0, 255].
cv::Mat ColorJitter(const cv::Mat& rgb, double brightness, double contrast, double saturation);

// Kinect-like sensor effects (SensorEffectsConfig) on a rendered frame, in
// place, at its own resolution: holes on dark surfaces, disparity
// quantisation, colour/depth misregistration, vignetting, motion blur, JPEG.
// rgb CV_8UC3, depth CV_32F metres (either may be empty).
void ApplySensorEffects(const SensorEffectsConfig& config, std::mt19937_64& rng, cv::Mat* rgb,
                        cv::Mat* depth);

}  // namespace s2d::train
