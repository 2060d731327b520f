#include "s2d/densify/depth_predictor.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "backends.h"
#include "fills/fills.h"
#include "s2d/core/config.h"
#include "s2d/core/error.h"
#include "s2d/core/limits.h"

namespace s2d {
namespace {

std::string Join(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

std::string SizeString(const cv::Mat& m) {
  return std::to_string(m.cols) + "x" + std::to_string(m.rows);
}

std::string TypeString(const cv::Mat& m) { return cv::typeToString(m.type()); }

}  // namespace

std::vector<std::string> DepthPredictor::AvailableBackends() {
  return {"cnn", "torchscript", "nearest", "delaunay", "ipbasic", "bilateral"};
}

void DepthPredictorOptions::Check() const {
  const auto backends = DepthPredictor::AvailableBackends();
  CheckField(std::find(backends.begin(), backends.end(), backend) != backends.end(),
             "densify", "backend", backend, ("unknown backend (" + Join(backends) + ")").c_str());
  CheckField(num_threads >= 1, "densify", "num_threads", num_threads, "must be >= 1");
  CheckField(std::isfinite(max_distance_to_sample_px), "densify", "max_distance_to_sample_px",
             max_distance_to_sample_px, "must be finite (<= 0 = no cap)");
  CheckField(confidence_distance_px > 0 && std::isfinite(confidence_distance_px), "densify",
             "confidence_distance_px", confidence_distance_px, "must be > 0");
  CheckField(confidence_spread > 0 && std::isfinite(confidence_spread), "densify",
             "confidence_spread", confidence_spread, "must be > 0");
  CheckField(confidence_window_px >= 3 && confidence_window_px % 2 == 1, "densify",
             "confidence_window_px", confidence_window_px, "must be odd and >= 3");
  CheckField(confidence_disagreement >= 0 && std::isfinite(confidence_disagreement), "densify",
             "confidence_disagreement", confidence_disagreement, "must be >= 0 (0 = off)");
  CheckField(min_confidence >= 0 && min_confidence <= 1, "densify", "min_confidence",
             min_confidence, "must be in [0, 1] (0 = the convex hull alone)");
}

std::unique_ptr<DepthPredictor> DepthPredictor::Create(const DepthPredictorOptions& requested) {
  requested.Check();
  DepthPredictorOptions options = requested;
  options.num_threads = CapThreadCount(options.num_threads, "densify.num_threads");
  if (options.backend == "cnn") return internal::CreateCnnPredictor(options);
  if (options.backend == "torchscript") return internal::CreateTorchScriptPredictor(options);
  if (auto fill = internal::CreateClassicalFill(options)) return fill;
  throw Error("unknown depth predictor backend '" + options.backend + "' (available: " +
              Join(AvailableBackends()) + ")");
}

void CheckPredictorInputs(const cv::Mat& rgb, const cv::Mat& sparse, bool needs_rgb,
                          const std::string& backend) {
  Require(!sparse.empty(), backend + ": the sparse depth image is empty");
  Require(sparse.type() == CV_32FC1, backend + ": sparse depth must be CV_32FC1 metres, got " +
                                         TypeString(sparse));
  // A network scales the frame to its input height: an extreme aspect ratio
  // would make the scaled frame (and its tensor) enormous.
  CheckFrameSize(sparse.cols, sparse.rows, backend + ": input");
  if (rgb.empty()) {
    Require(!needs_rgb, backend + ": this backend needs the RGB image, got none");
    return;
  }
  Require(rgb.type() == CV_8UC3,
          backend + ": rgb must be CV_8UC3 (RGB order), got " + TypeString(rgb));
  Require(rgb.size() == sparse.size(), backend + ": rgb is " + SizeString(rgb) +
                                           " but sparse depth is " + SizeString(sparse));
}

DensePrediction DepthPredictor::Predict(const cv::Mat& rgb, const cv::Mat& sparse) {
  CheckPredictorInputs(rgb, sparse, NeedsRgb(), Name());
  const auto start = std::chrono::steady_clock::now();
  DensePrediction out;
  out.depth = PredictDepth(rgb, sparse);
  Require(out.depth.type() == CV_32FC1 && out.depth.size() == sparse.size(),
          Name() + ": backend returned " + TypeString(out.depth) + " " + SizeString(out.depth) +
              ", expected CV_32FC1 " + SizeString(sparse));
  out.trusted = TrustedRegion(sparse, options_.max_distance_to_sample_px);
  out.confidence = DepthConfidence(sparse, options_.confidence_distance_px,
                                   options_.confidence_spread, options_.confidence_window_px);
  out.confidence.setTo(0, out.trusted == 0);
  out.sample_confidence = out.confidence;
  out.confidence = CombinedConfidence(out.sample_confidence, out.depth, sparse, Name(),
                                      options_.confidence_disagreement);
  if (options_.min_confidence > 0) out.trusted.setTo(0, out.confidence < options_.min_confidence);
  out.elapsed_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return out;
}

cv::Mat DepthConfidence(const cv::Mat& sparse, double distance_px, double spread_ref,
                        int window_px) {
  Require(!sparse.empty() && sparse.type() == CV_32FC1,
          "DepthConfidence: sparse depth must be a non-empty CV_32FC1 image");
  Require(distance_px > 0 && spread_ref > 0 && window_px >= 3 && window_px % 2 == 1,
          "DepthConfidence: distance_px and spread_ref must be > 0, window_px odd and >= 3");
  cv::Mat confidence(sparse.size(), CV_32F, cv::Scalar(0));
  const cv::Mat has_sample = sparse > 0;
  if (cv::countNonZero(has_sample) == 0) return confidence;
  cv::Mat distance;
  cv::distanceTransform(~has_sample, distance, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  // Max and min of the samples in the window (no sample: max 0, min +big).
  const cv::Mat window = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(window_px, window_px));
  cv::Mat high, low, for_min = sparse.clone();
  for_min.setTo(std::numeric_limits<float>::max(), ~has_sample);
  cv::dilate(sparse, high, window);
  cv::erode(for_min, low, window);
  const float inv_distance = static_cast<float>(1.0 / distance_px);
  const float inv_spread = static_cast<float>(1.0 / spread_ref);
  for (int r = 0; r < sparse.rows; ++r) {
    const float* d = distance.ptr<float>(r);
    const float* hi = high.ptr<float>(r);
    const float* lo = low.ptr<float>(r);
    float* c = confidence.ptr<float>(r);
    for (int col = 0; col < sparse.cols; ++col) {
      const float spread = hi[col] > 0 && lo[col] <= hi[col] ? (hi[col] - lo[col]) / hi[col] : 0.f;
      c[col] = std::exp2(-(d[col] * inv_distance + spread * inv_spread));
    }
  }
  return confidence;
}

cv::Mat AgreementConfidence(const cv::Mat& depth, const cv::Mat& reference, double relative_ref) {
  Require(!depth.empty() && depth.type() == CV_32FC1 && reference.type() == CV_32FC1 &&
              reference.size() == depth.size(),
          "AgreementConfidence: depth and reference must be CV_32FC1 images of one size");
  Require(relative_ref > 0, "AgreementConfidence: relative_ref must be > 0");
  cv::Mat agreement(depth.size(), CV_32F);
  const float inv_ref = static_cast<float>(1.0 / relative_ref);
  for (int r = 0; r < depth.rows; ++r) {
    const float* d = depth.ptr<float>(r);
    const float* ref = reference.ptr<float>(r);
    float* a = agreement.ptr<float>(r);
    for (int c = 0; c < depth.cols; ++c)
      a[c] = d[c] > 0 ? std::exp2(-std::abs(d[c] - ref[c]) / d[c] * inv_ref) : 0.f;
  }
  return agreement;
}

cv::Mat AgreementReference(const std::string& backend, const cv::Mat& sparse) {
  Require(!sparse.empty() && sparse.type() == CV_32FC1,
          "AgreementReference: sparse depth must be a non-empty CV_32FC1 image");
  return backend == "delaunay" ? internal::FillNearest(sparse) : internal::FillDelaunay(sparse);
}

cv::Mat CombinedConfidence(const cv::Mat& sample_confidence, const cv::Mat& depth,
                           const cv::Mat& sparse, const std::string& backend, double disagreement) {
  Require(sample_confidence.type() == CV_32FC1 && sample_confidence.size() == depth.size(),
          "CombinedConfidence: sample confidence must be CV_32F of the depth's size");
  if (!(disagreement > 0)) return sample_confidence;
  // Into a new image: the caller keeps sample_confidence.
  cv::Mat combined;
  cv::multiply(sample_confidence,
               AgreementConfidence(depth, AgreementReference(backend, sparse), disagreement),
               combined);
  return combined;
}

cv::Mat TrustedRegion(const cv::Mat& sparse, double max_distance_px) {
  Require(!sparse.empty() && sparse.type() == CV_32FC1,
          "TrustedRegion: sparse depth must be a non-empty CV_32FC1 image");
  cv::Mat mask = cv::Mat::zeros(sparse.size(), CV_8U);
  const cv::Mat has_sample = sparse > 0;  // NaN compares false: not a sample
  std::vector<cv::Point> points;
  cv::findNonZero(has_sample, points);
  if (points.size() < 3) return mask;
  std::vector<cv::Point> hull;
  cv::convexHull(points, hull);
  // Integer points: a collinear set has exactly zero hull area.
  if (hull.size() < 3 || cv::contourArea(hull) <= 0) return mask;
  cv::fillConvexPoly(mask, hull, cv::Scalar(255), cv::LINE_8);
  // The polygon fill also sets boundary pixels whose centre is up to half a pixel
  // outside the hull; keep exactly the centres inside or on it, so that what is
  // trusted is what an interpolation inside the hull covers.
  cv::Mat interior;
  cv::erode(mask, interior, cv::Mat(), cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  std::vector<cv::Point> border;
  cv::findNonZero(mask - interior, border);
  for (const cv::Point& p : border)
    if (cv::pointPolygonTest(hull, cv::Point2f(p), false) < 0) mask.at<uint8_t>(p) = 0;
  if (max_distance_px > 0) {
    cv::Mat distance;
    cv::distanceTransform(~has_sample, distance, cv::DIST_L2, cv::DIST_MASK_PRECISE);
    mask.setTo(0, distance > max_distance_px);
  }
  return mask;
}

}  // namespace s2d
