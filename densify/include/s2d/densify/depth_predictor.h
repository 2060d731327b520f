#pragma once
// One interface for every way of turning sparse depth into dense depth: the
// CNN (LibTorch, built in), a user's TorchScript model, and classical fills.
// Modelled on COLMAP's feature extractor: options -> Create() factory; the heavy
// runtime stays behind it in densify/src.
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace s2d {

struct DepthPredictorOptions {
  // "cnn", "torchscript", "nearest", "delaunay", "ipbasic", "bilateral".
  std::string backend = "cnn";
  // Model file for "cnn" (our format, see model_file.h) or "torchscript" (a traced module).
  std::string model_path;
  int num_threads = 2;  // intra-op threads for LibTorch backends
  // Trusted region: the convex hull of the samples, further limited to pixels
  // within this distance of a sample (px, at input resolution); <= 0 = no cap.
  double max_distance_to_sample_px = 0;
  // Per-pixel confidence in [0, 1] (DensePrediction::confidence), the same for
  // every backend: it halves every confidence_distance_px from the nearest
  // sample, and halves where the samples within confidence_window_px disagree
  // by confidence_spread of their depth (every fill blends across depth edges).
  double confidence_distance_px = 20;  // px, > 0
  double confidence_spread = 0.1;      // relative depth spread (max - min) / max, > 0
  int confidence_window_px = 31;       // px, odd, >= 3
  // Where the backend departs from a plain interpolation of the same samples,
  // it guesses: the confidence also halves every confidence_disagreement of
  // relative difference between its depth and the Delaunay fill's (the
  // delaunay backend is compared with the nearest-sample fill). Costs one
  // extra fill per call (0 = off; `s2d densemap` uses 0.05).
  double confidence_disagreement = 0;
  // Trusted region = convex hull of the samples ∩ confidence >= min_confidence
  // (0 = the hull alone, the paper's region).
  double min_confidence = 0;

  template <class V>
  void VisitFields(V& v) {
    v("backend", backend);
    v("model_path", model_path);
    v("num_threads", num_threads);
    v("max_distance_to_sample_px", max_distance_to_sample_px);
    v("confidence_distance_px", confidence_distance_px);
    v("confidence_spread", confidence_spread);
    v("confidence_window_px", confidence_window_px);
    v("confidence_disagreement", confidence_disagreement);
    v("min_confidence", min_confidence);
  }
  void Check() const;  // throws s2d::Error naming the bad field
};

struct DensePrediction {
  cv::Mat depth;    // CV_32F metres at the input image's resolution
  cv::Mat trusted;  // CV_8U, 255 inside the trusted region (convex hull ∩ confidence >= min)
  // CV_32F in [0, 1] (DepthConfidence, times AgreementConfidence with
  // confidence_disagreement), 0 outside the convex hull
  cv::Mat confidence;
  // DepthConfidence alone (how near and how consistent the samples are), 0
  // outside the hull: what TSDF fusion weighs each pixel by. The same image
  // as `confidence` without confidence_disagreement.
  cv::Mat sample_confidence;
  double elapsed_ms = 0;
};

class DepthPredictor {
 public:
  virtual ~DepthPredictor() = default;
  // Builds the backend; throws s2d::Error for an unknown backend, a missing or
  // mismatched model file (naming the path and what differs).
  static std::unique_ptr<DepthPredictor> Create(const DepthPredictorOptions& options);

  virtual std::string Name() const = 0;
  // Whether Predict needs rgb (image-guided methods and RGB/RGBd networks).
  virtual bool NeedsRgb() const = 0;

  // rgb: CV_8UC3 in RGB order (may be empty when !NeedsRgb()); sparse: CV_32F
  // metres, 0 = no sample, same size as rgb. Any size: resizing and cropping to a
  // network's input happens inside and the result comes back at the input size.
  // Throws s2d::Error for wrong types or mismatched sizes.
  virtual cv::Mat PredictDepth(const cv::Mat& rgb, const cv::Mat& sparse) = 0;

  // PredictDepth + trusted region + timing.
  DensePrediction Predict(const cv::Mat& rgb, const cv::Mat& sparse);

  // Names of all backends this build has, for --help and errors.
  static std::vector<std::string> AvailableBackends();

 protected:
  DepthPredictorOptions options_;
};

// The input checks every backend's PredictDepth runs: sparse non-empty CV_32FC1;
// rgb CV_8UC3 of the same size (required when needs_rgb, else may be empty).
// Throws s2d::Error "<backend>: ..." saying what is wrong.
void CheckPredictorInputs(const cv::Mat& rgb, const cv::Mat& sparse, bool needs_rgb,
                          const std::string& backend);

// CV_8U mask, 255 inside the convex hull of the non-zero pixels of `sparse`
// and (when max_distance_px > 0) within that distance of one. Fewer than 3
// non-collinear samples -> empty (all zero) mask.
cv::Mat TrustedRegion(const cv::Mat& sparse, double max_distance_px = 0);

// CV_32F confidence in [0, 1] of any fill of `sparse` (see DepthPredictorOptions):
// 2^-(d / distance_px) * 2^-(spread / spread_ref), d = distance to the nearest
// sample, spread = (max - min) / max of the samples within window_px. No
// samples -> all zero. Throws s2d::Error on a bad image or parameter.
cv::Mat DepthConfidence(const cv::Mat& sparse, double distance_px, double spread_ref,
                        int window_px);

// CV_32F in [0, 1]: 2^-(|depth - reference| / depth / relative_ref) per pixel,
// 0 where depth is not positive. depth and reference: CV_32F of one size.
// Throws s2d::Error on a bad image or relative_ref <= 0.
cv::Mat AgreementConfidence(const cv::Mat& depth, const cv::Mat& reference, double relative_ref);

// The plain interpolation a backend's depth is compared with for
// AgreementConfidence: the Delaunay fill of `sparse`, or for the delaunay
// backend itself the nearest-sample fill.
cv::Mat AgreementReference(const std::string& backend, const cv::Mat& sparse);

// What DepthPredictor::Predict makes its `confidence` of: sample_confidence
// (DepthConfidence, 0 outside the hull) times AgreementConfidence of `depth`
// against AgreementReference(backend, sparse), as a new image; with
// disagreement <= 0, sample_confidence itself.
cv::Mat CombinedConfidence(const cv::Mat& sample_confidence, const cv::Mat& depth,
                           const cv::Mat& sparse, const std::string& backend, double disagreement);

}  // namespace s2d
