#include "s2d/densify/evaluation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <random>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "s2d/core/dataset.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/image_io.h"
#include "s2d/core/plot.h"
#include "s2d/core/progress.h"
#include "s2d/densify/depth_predictor.h"
#include "training_data.h"
#include "training_internal.h"

namespace s2d {
namespace {

constexpr int kSyntheticViewsPerRoom = 8;
constexpr int kSyntheticWidth = 320, kSyntheticHeight = 240;

bool IsModelMethod(const std::string& m, std::string* path) {
  if (m.rfind("model:", 0) == 0) {
    *path = m.substr(6);
    return true;
  }
  if (m.size() > 5 && m.substr(m.size() - 5) == ".s2dm") {
    *path = m;
    return true;
  }
  return false;
}

// A method under test: a trained model (on the crop) or a classical fill.
struct Method {
  std::string name;
  std::unique_ptr<train::CropPredictor> model;
  std::unique_ptr<DepthPredictor> classical;
  cv::Mat Predict(const cv::Mat& rgb, const cv::Mat& sparse) {
    return model ? model->Predict(rgb, sparse) : classical->PredictDepth(rgb, sparse);
  }
  bool NeedsSamples() const { return !model; }
};

std::string Fmt(double v, int digits = 3) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

constexpr int kBootstrapResamples = 2000;

// Per-frame RMSE and group over the frames the mean counts (with valid ground
// truth: the same frames for every method, since all see the same crops).
struct FrameValues {
  std::vector<double> rmse;
  std::vector<int> groups;
};
FrameValues FrameRmse(const EvalReport& report, const EvalRow& row) {
  FrameValues v;
  for (size_t i = 0; i < row.per_frame.size(); ++i)
    if (row.per_frame[i].valid_pixels > 0) {
      v.rmse.push_back(row.per_frame[i].rmse);
      v.groups.push_back(report.frame_groups.at(i));
    }
  return v;
}

// Intervals of each row, and its ratio to the best classical fill of its count.
void AddIntervals(const std::vector<bool>& is_fill, size_t first_row, EvalReport* report) {
  std::vector<EvalRow>& rows = report->rows;
  const EvalRow* best_fill = nullptr;
  for (size_t k = first_row; k < rows.size(); ++k)
    if (is_fill[k - first_row] && rows[k].note.empty() &&
        (!best_fill || rows[k].metrics.rmse < best_fill->metrics.rmse))
      best_fill = &rows[k];
  const std::vector<double> fill_rmse =
      best_fill ? FrameRmse(*report, *best_fill).rmse : std::vector<double>();
  for (size_t k = first_row; k < rows.size(); ++k) {
    EvalRow& r = rows[k];
    if (!r.note.empty() || r.per_frame.empty()) continue;
    const FrameValues v = FrameRmse(*report, r);
    const Interval ci = BootstrapMeanRatio(v.rmse, {}, v.groups);
    r.rmse_ci_low = ci.low;
    r.rmse_ci_high = ci.high;
    if (!best_fill || best_fill->metrics.rmse <= 0) continue;
    r.baseline = best_fill->method;
    r.ratio_to_baseline = r.metrics.rmse / best_fill->metrics.rmse;
    const Interval ratio = BootstrapMeanRatio(v.rmse, fill_rmse, v.groups);
    r.ratio_ci_low = ratio.low;
    r.ratio_ci_high = ratio.high;
  }
}

}  // namespace

Interval BootstrapMeanRatio(const std::vector<double>& a, const std::vector<double>& b,
                            const std::vector<int>& groups) {
  if ((!b.empty() && b.size() != a.size()) || (!groups.empty() && groups.size() != a.size()))
    throw Error("BootstrapMeanRatio: " + std::to_string(a.size()) + " values against " +
                std::to_string(b.size()) + " and " + std::to_string(groups.size()) + " groups");
  if (a.empty()) return {};
  // The members of each group.
  std::map<int, std::vector<size_t>> by_group;
  for (size_t i = 0; i < a.size(); ++i) by_group[groups.empty() ? int(i) : groups[i]].push_back(i);
  std::vector<std::vector<size_t>> members;
  for (auto& g : by_group) members.push_back(std::move(g.second));
  std::mt19937_64 rng(20180521);  // fixed: the same report every run
  std::uniform_int_distribution<size_t> pick(0, members.size() - 1);
  std::vector<double> stats;
  stats.reserve(kBootstrapResamples);
  for (int k = 0; k < kBootstrapResamples; ++k) {
    double sum_a = 0, sum_b = 0;
    for (size_t j = 0; j < members.size(); ++j)
      for (size_t i : members[pick(rng)]) {
        sum_a += a[i];
        sum_b += b.empty() ? 1.0 : b[i];
      }
    if (sum_b > 0) stats.push_back(sum_a / sum_b);
  }
  if (stats.empty()) return {};
  std::sort(stats.begin(), stats.end());
  const auto at = [&](double q) {
    return stats[std::min(stats.size() - 1, static_cast<size_t>(q * (stats.size() - 1) + 0.5))];
  };
  return {at(0.025), at(0.975)};
}

std::vector<EvalFrame> LoadEvalFrames(const std::string& dataset, int max_frames, int num_threads,
                                      const SequenceOptions& sequence_options) {
  std::vector<EvalFrame> frames;
  if (dataset.rfind("synthetic:", 0) == 0) {
    int seed = 0, count = 0;
    double plain_wall_chance = 0;
    char extra = 0;
    const int fields = std::sscanf(dataset.c_str(), "synthetic:%d:%d:%lf%c", &seed, &count,
                                   &plain_wall_chance, &extra);
    if ((fields != 2 && fields != 3) || count <= 0 || plain_wall_chance < 0 ||
        plain_wall_chance > 1) {
      throw Error("dataset '" + dataset +
                  "': expected synthetic:<seed>:<frames>[:<plain wall chance 0..1>]");
    }
    if (max_frames > 0) count = std::min(count, max_frames);
    for (int k = 0; static_cast<int>(frames.size()) < count; ++k) {
      std::vector<cv::Mat> rgbs, depths;
      const int views = std::min(kSyntheticViewsPerRoom, count - static_cast<int>(frames.size()));
      train::RenderSyntheticViews(seed + k, views, kSyntheticWidth, kSyntheticHeight,
                                  plain_wall_chance, num_threads, &rgbs, &depths);
      for (size_t v = 0; v < rgbs.size() && static_cast<int>(frames.size()) < count; ++v) {
        const std::string room = "synthetic_" + std::to_string(seed + k);
        frames.push_back({room + "_" + std::to_string(v), rgbs[v], depths[v], room});
      }
    }
    return frames;
  }
  const auto sequence = OpenSequence(dataset, sequence_options);
  if (!sequence->HasDepth())
    throw Error(dataset + ": the sequence has no ground-truth depth to evaluate against");
  const size_t n = sequence->size();
  const size_t take = max_frames > 0 ? std::min<size_t>(n, max_frames) : n;
  for (size_t k = 0; k < take; ++k) {
    const size_t i = take == n ? k : k * n / take;
    RgbdFrame f = sequence->Frame(i);
    if (f.depth.empty()) throw Error(dataset + ": frame " + std::to_string(i) + " has no depth");
    frames.push_back({f.name.empty() ? std::to_string(i) : f.name, f.rgb, f.depth, ""});
  }
  return frames;
}

cv::Mat MakePanel(const cv::Mat& rgb, const cv::Mat& sparse, const cv::Mat& pred,
                  const cv::Mat& gt) {
  double max_gt = 0;
  cv::minMaxLoc(gt, nullptr, &max_gt);
  if (max_gt <= 0) max_gt = 1;
  // Dilate samples so single pixels are visible; keep their value.
  cv::Mat sparse_big;
  cv::dilate(sparse, sparse_big, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
  // |error| map: turbo from blue (0) to red (>= 10 % of the farthest depth);
  // black where there is no ground truth.
  const double max_err = std::max(0.05, 0.1 * max_gt);
  cv::Mat err8(gt.size(), CV_8U, cv::Scalar(0));
  for (int r = 0; r < gt.rows; ++r)
    for (int c = 0; c < gt.cols; ++c)
      if (gt.at<float>(r, c) > 0) {
        const double e = std::abs(pred.at<float>(r, c) - gt.at<float>(r, c)) / max_err;
        err8.at<uint8_t>(r, c) = cv::saturate_cast<uint8_t>(255 * std::min(1.0, e));
      }
  cv::Mat err_bgr, err_rgb;
  cv::applyColorMap(err8, err_bgr, cv::COLORMAP_TURBO);
  cv::cvtColor(err_bgr, err_rgb, cv::COLOR_BGR2RGB);
  err_rgb.setTo(cv::Scalar::all(0), gt <= 0);
  std::vector<cv::Mat> tiles = {rgb.clone(), ColorizeDepth(sparse_big, 0, max_gt),
                                ColorizeDepth(pred, 0, max_gt), ColorizeDepth(gt, 0, max_gt),
                                err_rgb};
  cv::Mat row;
  cv::hconcat(tiles, row);
  return row;
}

EvalReport RunEvaluation(const EvalOptions& options) {
  if (options.methods.empty()) throw Error("eval: no method given (--model or --method)");
  if (options.samples.empty()) throw Error("eval: no sample counts given (--samples)");
  for (int m : options.samples)
    if (m < 0) throw Error("eval: --samples " + std::to_string(m) + ": must be >= 0");
  options.sampler.Check();

  std::vector<Method> methods;
  ModelSpec geometry;
  geometry.resize_height = options.resize_height;
  geometry.input_height = options.crop_height;
  geometry.input_width = options.crop_width;
  bool have_model_geometry = false;
  for (const std::string& m : options.methods) {
    Method method;
    std::string path;
    if (IsModelMethod(m, &path)) {
      method.model = train::CropPredictor::Load(path, options.num_threads);
      const ModelSpec& spec = method.model->spec();
      std::string stem = path.substr(path.find_last_of('/') + 1);
      if (stem.size() > 5 && stem.substr(stem.size() - 5) == ".s2dm")
        stem = stem.substr(0, stem.size() - 5);
      method.name = stem + " (" + spec.modality + ")";
      if (have_model_geometry &&
          (spec.input_height != geometry.input_height || spec.input_width != geometry.input_width ||
           spec.resize_height != geometry.resize_height)) {
        throw Error("eval: " + path + " has another input geometry than the first model");
      }
      geometry.resize_height = spec.resize_height;
      geometry.input_height = spec.input_height;
      geometry.input_width = spec.input_width;
      have_model_geometry = true;
    } else {
      DepthPredictorOptions o;
      o.backend = m;
      o.num_threads = options.num_threads;
      method.classical = DepthPredictor::Create(o);
      method.name = m;
    }
    methods.push_back(std::move(method));
  }

  const std::vector<EvalFrame> frames =
      LoadEvalFrames(options.dataset, options.max_frames, options.num_threads, options.sequence);
  if (frames.empty()) throw Error("eval: " + options.dataset + ": no frames");
  if (!options.output_dir.empty()) MakeDirectories(options.output_dir);

  EvalReport report;
  report.dataset = options.dataset;
  report.confidence_disagreement = options.confidence_disagreement;
  std::map<std::string, int> group_index;
  for (const EvalFrame& f : frames) {
    report.frame_names.push_back(f.name);
    const std::string group = f.group.empty() ? "frame " + f.name : f.group;
    const auto it = group_index.emplace(group, static_cast<int>(group_index.size())).first;
    report.frame_groups.push_back(it->second);
  }
  report.num_groups = static_cast<int>(group_index.size());
  std::vector<bool> is_fill;
  for (const Method& m : methods) is_fill.push_back(m.NeedsSamples());
  // Panels at the requested count, or the largest count given.
  int panel_m = options.samples.back();
  for (int m : options.samples)
    if (m == options.panel_samples) panel_m = m;

  // Pixels (every 2nd in x and y) of the sparsification curves, per method.
  std::vector<std::vector<std::pair<float, float>>> curve_pixels(methods.size());
  const DepthPredictorOptions confidence_options;

  ProgressBar progress("eval", options.samples.size() * frames.size());
  size_t done = 0;
  for (int m : options.samples) {
    std::vector<std::vector<DepthMetrics>> per_frame(methods.size());
    std::vector<double> ms(methods.size(), 0);
    SamplerOptions sampler = options.sampler;
    sampler.num_samples = m;
    for (size_t i = 0; i < frames.size(); ++i) {
      // The same crop and samples for every method.
      const train::Sample s =
          train::MakeEvalSample(frames[i].rgb, frames[i].depth, geometry, sampler,
                                train::MixSeed(options.seed, i * 100003 + m));
      std::vector<cv::Mat> panel_rows;
      for (size_t k = 0; k < methods.size(); ++k) {
        if (m == 0 && methods[k].NeedsSamples()) continue;
        const auto t0 = std::chrono::steady_clock::now();
        const cv::Mat pred = methods[k].Predict(s.rgb, s.sparse);
        ms[k] += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                     .count();
        per_frame[k].push_back(ComputeDepthMetrics(pred, s.depth));
        if (m == panel_m && m > 0) {
          cv::Mat sample_confidence = DepthConfidence(
              s.sparse, confidence_options.confidence_distance_px,
              confidence_options.confidence_spread, confidence_options.confidence_window_px);
          sample_confidence.setTo(0, TrustedRegion(s.sparse) == 0);
          const cv::Mat confidence = CombinedConfidence(
              sample_confidence, pred, s.sparse, methods[k].name, options.confidence_disagreement);
          for (int r = 0; r < pred.rows; r += 2) {
            for (int c = 0; c < pred.cols; c += 2) {
              const float g = s.depth.at<float>(r, c), p = pred.at<float>(r, c);
              if (g > 0 && std::isfinite(p))
                curve_pixels[k].emplace_back(confidence.at<float>(r, c), (p - g) * (p - g));
            }
          }
        }
        if (!options.output_dir.empty() && m == panel_m &&
            static_cast<int>(i) < options.num_panels) {
          cv::Mat row = MakePanel(s.rgb, s.sparse, pred, s.depth);
          cv::putText(row, methods[k].name, {s.rgb.cols * 2 + 6, 18}, cv::FONT_HERSHEY_SIMPLEX,
                      0.5, {255, 255, 255}, 1, cv::LINE_AA);
          panel_rows.push_back(row);
        }
      }
      if (!panel_rows.empty()) {
        cv::Mat panel;
        cv::vconcat(panel_rows, panel);
        WriteImage(JoinPath(options.output_dir, "panel_" + std::to_string(i) + "_m" +
                                                   std::to_string(m) + ".png"),
                   panel, true);
      }
      if (!options.quiet) progress.Update(++done);
    }
    const size_t first_row = report.rows.size();
    for (size_t k = 0; k < methods.size(); ++k) {
      EvalRow row;
      row.method = methods[k].name;
      row.samples = m;
      if (m == 0 && methods[k].NeedsSamples()) {
        row.note = "needs samples";
      } else {
        DepthMetricsAverage average;
        for (const DepthMetrics& f : per_frame[k]) average.Add(f);
        row.frames = average.count();
        row.metrics = average.Mean();
        row.ms_per_frame = ms[k] / frames.size();
        row.per_frame = std::move(per_frame[k]);
      }
      report.rows.push_back(row);
    }
    AddIntervals(is_fill, first_row, &report);
  }
  if (!options.quiet) progress.Finish();
  for (size_t k = 0; k < methods.size(); ++k) {
    if (curve_pixels[k].empty()) continue;
    SparsificationCurve curve = ComputeSparsification(std::move(curve_pixels[k]));
    curve.method = methods[k].name;
    curve.samples = panel_m;
    report.sparsification.push_back(std::move(curve));
  }
  if (!options.output_dir.empty()) {
    AtomicWriteText(JoinPath(options.output_dir, "eval.csv"), EvalTableCsv(report));
    AtomicWriteText(JoinPath(options.output_dir, "eval.md"), EvalTableMarkdown(report));
    AtomicWriteText(JoinPath(options.output_dir, "per_frame.csv"), EvalPerFrameCsv(report));
    WriteEvalPlot(JoinPath(options.output_dir, "accuracy_vs_samples.png"), report);
    if (!report.sparsification.empty())
      WriteSparsificationPlot(JoinPath(options.output_dir, "sparsification.png"), report);
  }
  return report;
}

SparsificationCurve ComputeSparsification(std::vector<std::pair<float, float>> pixels) {
  SparsificationCurve curve;
  if (pixels.empty()) return curve;
  const auto curve_of = [&](std::vector<double>* out) {
    // Prefix sums of the squared errors in the sorted order: the most trusted first.
    std::vector<double> prefix(pixels.size() + 1, 0);
    for (size_t i = 0; i < pixels.size(); ++i) prefix[i + 1] = prefix[i] + pixels[i].second;
    for (int step = 1; step <= 20; ++step) {
      const size_t n = std::max<size_t>(1, pixels.size() * step / 20);
      out->push_back(std::sqrt(prefix[n] / n));
    }
  };
  for (int step = 1; step <= 20; ++step) curve.fraction_kept.push_back(step / 20.0);
  // Ties in confidence (every sample pixel is 1) keep the pixel order.
  std::stable_sort(pixels.begin(), pixels.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  curve_of(&curve.rmse);
  std::sort(pixels.begin(), pixels.end(),
            [](const auto& a, const auto& b) { return a.second < b.second; });
  curve_of(&curve.oracle_rmse);
  double area = 0;
  for (size_t i = 0; i < curve.rmse.size(); ++i) area += curve.rmse[i] - curve.oracle_rmse[i];
  curve.ause = area / curve.rmse.size();
  return curve;
}

void WriteSparsificationPlot(const std::string& path, const EvalReport& report) {
  std::vector<PlotSeries> series;
  for (const SparsificationCurve& c : report.sparsification) {
    PlotSeries s;
    s.label = c.method;
    s.x = c.fraction_kept;
    s.y = c.rmse;
    series.push_back(std::move(s));
  }
  PlotOptions o;
  o.title = "Sparsification: RMSE of the most confident pixels, " + report.dataset +
            (report.sparsification.empty() ? ""
                                           : ", " + std::to_string(report.sparsification[0].samples) +
                                                 " samples");
  o.x_label = "fraction of pixels kept (least confident dropped first)";
  o.y_label = "RMSE (m)";
  WritePlot(path, series, o);
}

namespace {
std::string EvalMainTables(const EvalReport& report);

std::string SparsificationMarkdown(const EvalReport& report) {
  if (report.sparsification.empty()) return "";
  std::ostringstream s;
  s << "\nSparsification (RMSE in m of the pixels kept when the least confident go first; "
       "confidence from the distance to the nearest sample and the spread of the samples "
       "around";
  if (report.confidence_disagreement > 0)
    s << ", halved per " << 100 * report.confidence_disagreement
      << " % of difference from the Delaunay fill (delaunay: from the nearest fill)";
  s << "; 0 outside the convex hull; " << report.sparsification[0].samples
    << " samples). AUSE: mean gap to the oracle that drops the largest errors first.\n\n";
  s << "| method |";
  const std::vector<size_t> columns = {1, 3, 5, 9, 13, 17, 19};  // 10 % .. 100 %
  for (size_t c : columns) s << " kept " << std::lround(100 * report.sparsification[0].fraction_kept[c]) << " % |";
  s << " AUSE (m) |\n|---|";
  for (size_t i = 0; i < columns.size(); ++i) s << "---:|";
  s << "---:|\n";
  for (const SparsificationCurve& c : report.sparsification) {
    s << "| " << c.method << " |";
    for (size_t i : columns) s << " " << Fmt(c.rmse[i]) << " |";
    s << " " << Fmt(c.ause) << " |\n";
  }
  return s.str();
}
}  // namespace

std::string EvalTableMarkdown(const EvalReport& report) {
  std::string out = EvalMainTables(report);
  return out + SparsificationMarkdown(report);
}

namespace {
std::string EvalMainTables(const EvalReport& report) {
  std::ostringstream s;
  s << "| method | samples | frames | RMSE (m) | MAE (m) | REL | iRMSE (1/m) | delta1 | delta2 "
       "| delta3 | ms/frame |\n";
  s << "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const EvalRow& r : report.rows) {
    s << "| " << r.method << " | " << r.samples << " | ";
    if (!r.note.empty()) {
      s << "- | " << r.note << " | | | | | | | |\n";
      continue;
    }
    const DepthMetrics& m = r.metrics;
    s << r.frames << " | " << Fmt(m.rmse) << " | " << Fmt(m.mae) << " | " << Fmt(m.rel) << " | "
      << Fmt(m.irmse) << " | " << Fmt(m.delta1) << " | " << Fmt(m.delta2) << " | "
      << Fmt(m.delta3) << " | " << Fmt(r.ms_per_frame, 1) << " |\n";
  }
  bool any_ratio = false;
  for (const EvalRow& r : report.rows) any_ratio |= !r.baseline.empty() && r.baseline != r.method;
  if (!any_ratio) return s.str();
  const size_t n = report.frame_names.size();
  s << "\nRMSE against the best classical fill at the same count, on the same frames "
       "(95 % bootstrap intervals, resampling "
    << (report.num_groups == static_cast<int>(n)
            ? "the " + std::to_string(n) + " frames"
            : "the " + std::to_string(report.num_groups) + " groups (rooms) of the " +
                  std::to_string(n) + " frames")
    << "):\n\n";
  s << "| method | samples | RMSE (m) [95 % interval] | best fill | its RMSE (m) | ratio [95 % "
       "interval] |\n";
  s << "|---|---:|---:|---|---:|---:|\n";
  for (const EvalRow& r : report.rows) {
    if (r.baseline.empty() || r.baseline == r.method) continue;
    double fill_rmse = 0;
    for (const EvalRow& f : report.rows)
      if (f.method == r.baseline && f.samples == r.samples) fill_rmse = f.metrics.rmse;
    s << "| " << r.method << " | " << r.samples << " | " << Fmt(r.metrics.rmse) << " ["
      << Fmt(r.rmse_ci_low) << ", " << Fmt(r.rmse_ci_high) << "] | " << r.baseline << " | "
      << Fmt(fill_rmse) << " | " << Fmt(r.ratio_to_baseline, 2) << " ["
      << Fmt(r.ratio_ci_low, 2) << ", " << Fmt(r.ratio_ci_high, 2) << "] |\n";
  }
  return s.str();
}
}  // namespace

std::string EvalTableCsv(const EvalReport& report) {
  std::ostringstream s;
  s << "dataset,method,samples,frames,rmse,mae,rel,irmse,imae,lg10,delta1,delta2,delta3,"
       "ms_per_frame,note,rmse_ci_low,rmse_ci_high,baseline,ratio_to_baseline,ratio_ci_low,"
       "ratio_ci_high\n";
  for (const EvalRow& r : report.rows) {
    const DepthMetrics& m = r.metrics;
    s << report.dataset << "," << r.method << "," << r.samples << "," << r.frames << ",";
    if (r.note.empty()) {
      s << Fmt(m.rmse, 6) << "," << Fmt(m.mae, 6) << "," << Fmt(m.rel, 6) << ","
        << Fmt(m.irmse, 6) << "," << Fmt(m.imae, 6) << "," << Fmt(m.lg10, 6) << ","
        << Fmt(m.delta1, 6) << "," << Fmt(m.delta2, 6) << "," << Fmt(m.delta3, 6) << ","
        << Fmt(r.ms_per_frame, 3) << ",," << Fmt(r.rmse_ci_low, 6) << ","
        << Fmt(r.rmse_ci_high, 6) << "," << r.baseline << ",";
      if (!r.baseline.empty())
        s << Fmt(r.ratio_to_baseline, 6) << "," << Fmt(r.ratio_ci_low, 6) << ","
          << Fmt(r.ratio_ci_high, 6);
      else
        s << ",,";
      s << "\n";
    } else {
      s << ",,,,,,,,,," << r.note << ",,,,,,\n";
    }
  }
  return s.str();
}

std::string EvalPerFrameCsv(const EvalReport& report) {
  std::ostringstream s;
  s << "dataset,method,samples,frame,valid_pixels,rmse,mae,rel,irmse,delta1,delta2,delta3\n";
  for (const EvalRow& r : report.rows)
    for (size_t i = 0; i < r.per_frame.size(); ++i) {
      const DepthMetrics& m = r.per_frame[i];
      s << report.dataset << "," << r.method << "," << r.samples << ","
        << (i < report.frame_names.size() ? report.frame_names[i] : std::to_string(i)) << ","
        << m.valid_pixels << "," << Fmt(m.rmse, 6) << "," << Fmt(m.mae, 6) << ","
        << Fmt(m.rel, 6) << "," << Fmt(m.irmse, 6) << "," << Fmt(m.delta1, 6) << "," << Fmt(m.delta2, 6) << ","
        << Fmt(m.delta3, 6) << "\n";
    }
  return s.str();
}

void WriteEvalPlot(const std::string& path, const EvalReport& report) {
  // Two figures as the paper's fig. 7: RMSE (path) and delta1 (path with
  // "_delta1" before the extension), one line per method, log x axis.
  for (int which = 0; which < 2; ++which) {
    std::map<std::string, PlotSeries> by_method;
    std::vector<std::string> order;
    bool has_zero = false;
    for (const EvalRow& r : report.rows) {
      if (!r.note.empty()) continue;
      if (!by_method.count(r.method)) {
        order.push_back(r.method);
        by_method[r.method].label = r.method;
      }
      has_zero |= r.samples == 0;
      by_method[r.method].x.push_back(std::max(1, r.samples));  // 0 drawn at x = 1 (log axis)
      by_method[r.method].y.push_back(which == 0 ? r.metrics.rmse : r.metrics.delta1);
    }
    std::vector<PlotSeries> series;
    for (const std::string& m : order) series.push_back(by_method[m]);
    PlotOptions o;
    o.title = std::string(which == 0 ? "RMSE" : "delta1") + " vs samples, " + report.dataset +
              (has_zero ? " (x = 1: no samples)" : "");
    o.x_label = "number of depth samples";
    o.y_label = which == 0 ? "RMSE (m)" : "delta1";
    o.log_x = true;
    std::string out = path;
    if (which == 1) {
      const size_t dot = out.find_last_of('.');
      out = dot == std::string::npos ? out + "_delta1" : out.substr(0, dot) + "_delta1" + out.substr(dot);
    }
    WritePlot(out, series, o);
  }
}

}  // namespace s2d
