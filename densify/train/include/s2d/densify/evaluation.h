#pragma once
// Evaluation as the paper (`s2d eval`): methods (trained models and classical
// fills) side by side on a dataset, for several sample counts; RMSE, REL,
// delta1..3, MAE, iRMSE on the network crop (NYU-style resize + centre crop).
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "s2d/core/dataset.h"
#include "s2d/core/metrics.h"
#include "s2d/densify/sparse_depth.h"

namespace s2d {

// A frame with ground truth, full size.
struct EvalFrame {
  std::string name;
  cv::Mat rgb;    // CV_8UC3 RGB
  cv::Mat depth;  // CV_32F metres, 0 = invalid
  // Frames of one group (the views of one synthetic room) are alike, so the
  // bootstrap resamples them together; "" = a group of its own.
  std::string group;
};

// "synthetic:<seed>:<frames>[:<p>]": random views (8 per room) of procedural
// rooms with seeds seed, seed + 1, ... rendered at 320x240 (keep the seed away
// from the training seeds); p is the chance of each wall and the ceiling being
// plain paint (SynthConfig::plain_wall_chance, 0 if left out). Anything else:
// a folder OpenSequence() reads, with sequence_options. At most max_frames
// frames (evenly spaced; 0 = all). Frames without depth are an error.
std::vector<EvalFrame> LoadEvalFrames(const std::string& dataset, int max_frames,
                                      int num_threads = 2,
                                      const SequenceOptions& sequence_options = {});

struct EvalOptions {
  // "model:<path>" (or a path ending in .s2dm) = a trained model; otherwise a
  // classical DepthPredictor backend: nearest, delaunay, ipbasic, bilateral.
  std::vector<std::string> methods;
  std::string dataset;
  // How a dataset folder is opened: intrinsics override, depth registration
  // (e.g. kitchen_sequence's unregistered depth; docs/datasets.md).
  SequenceOptions sequence;
  std::vector<int> samples = {0, 20, 50, 200, 500};
  SamplerOptions sampler;  // num_samples is replaced by each entry of `samples`
  int max_frames = 0;      // 0 = all
  // Crop geometry for classical methods when no model gives one (NYU: 240 then 228x304).
  int resize_height = 240;  // px
  int crop_height = 228;    // px
  int crop_width = 304;     // px
  int num_threads = 2;
  int num_panels = 3;       // frames with a panel image (at the panel sample count)
  int panel_samples = 200;  // sample count of the panels
  std::string output_dir;   // "" = write nothing (tables, CSVs, plot, panels)
  bool quiet = false;
  uint64_t seed = 7;        // sampling seed (per frame and count: mixed)
  // The sparsification curves' confidence: DepthConfidence, times
  // AgreementConfidence with this (DepthPredictorOptions::confidence_disagreement;
  // 0 = DepthConfidence alone).
  double confidence_disagreement = 0;
};

struct EvalRow {
  std::string method;
  int samples = 0;
  size_t frames = 0;        // frames with valid ground truth
  DepthMetrics metrics;     // mean over frames
  std::vector<DepthMetrics> per_frame;  // in the order of EvalReport::frame_names
  double ms_per_frame = 0;  // prediction time
  std::string note;         // e.g. "needs samples" (row skipped)
  // How much the mean RMSE depends on which frames were drawn: its 95 %
  // bootstrap interval, resampling groups of frames (EvalFrame::group).
  double rmse_ci_low = 0, rmse_ci_high = 0;
  // Against the best classical fill at the same count (lowest mean RMSE; ""
  // when no fill ran): mean RMSE / the fill's mean RMSE on the same frames, and
  // its paired 95 % bootstrap interval.
  std::string baseline;
  double ratio_to_baseline = 0, ratio_ci_low = 0, ratio_ci_high = 0;
};

// RMSE against the fraction of pixels kept when the least confident go first
// (the confidence of DepthPredictor::Predict with the default
// DepthPredictorOptions and EvalOptions::confidence_disagreement; 0 outside the
// convex hull), and the same for the oracle that drops the largest errors first.
struct SparsificationCurve {
  std::string method;
  int samples = 0;
  std::vector<double> fraction_kept;  // 0.05 .. 1
  std::vector<double> rmse;           // m, by confidence
  std::vector<double> oracle_rmse;    // m, by error
  // Mean over the fractions of rmse - oracle_rmse (area between the curves;
  // 0 = the confidence orders pixels as well as their true errors do).
  double ause = 0;
};

struct EvalReport {
  std::string dataset;
  double confidence_disagreement = 0;  // EvalOptions', for the sparsification table's caption
  // At the panel sample count (EvalOptions::panel_samples, else the largest;
  // none when that is 0), one per method.
  std::vector<SparsificationCurve> sparsification;
  std::vector<std::string> frame_names;
  std::vector<int> frame_groups;  // group index per frame, 0 .. num_groups - 1
  int num_groups = 0;
  std::vector<EvalRow> rows;
};

struct Interval {
  double low = 0, high = 0;
};

// 95 % percentile bootstrap interval of sum(a) / sum(b) (b empty: of mean(a)),
// resampling groups with replacement: groups[i] is value i's group (empty =
// each value its own). a and b are paired: a resample takes the same values of
// both. Fixed seed, so a report is reproducible. a, b, groups: the same size.
Interval BootstrapMeanRatio(const std::vector<double>& a, const std::vector<double>& b = {},
                            const std::vector<int>& groups = {});

EvalReport RunEvaluation(const EvalOptions& options);

// The paper's table as markdown (followed by each method's RMSE against the
// best fill, with intervals) / CSV (the intervals as extra columns); one line
// per frame and row as CSV.
std::string EvalTableMarkdown(const EvalReport& report);
std::string EvalTableCsv(const EvalReport& report);
std::string EvalPerFrameCsv(const EvalReport& report);
// RMSE and delta1 against the number of samples (the paper's fig. 7), one
// line per method.
void WriteEvalPlot(const std::string& path, const EvalReport& report);
// RMSE vs the fraction of pixels kept (report.sparsification), one line per
// method; the oracles are left out of the figure (they are in the table).
void WriteSparsificationPlot(const std::string& path, const EvalReport& report);
// Of (confidence, squared error) pairs of pixels: the curve at fractions
// 0.05, 0.10, .., 1 (see SparsificationCurve).
SparsificationCurve ComputeSparsification(std::vector<std::pair<float, float>> confidence_and_sq_error);
// RGB | sparse | prediction | ground truth | |error| map, one row (CV_8UC3 RGB).
cv::Mat MakePanel(const cv::Mat& rgb, const cv::Mat& sparse, const cv::Mat& pred,
                  const cv::Mat& gt);

}  // namespace s2d
