// Training loop (the only training file that includes torch).
#define S2D_TRAINING_WITH_TORCH
#include "s2d/densify/training.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include <opencv2/imgproc.hpp>

#include "network.h"
#include "s2d/core/config.h"
#include "s2d/core/error.h"
#include "s2d/core/limits.h"
#include "s2d/core/file_util.h"
#include "s2d/core/metrics.h"
#include "s2d/core/plot.h"
#include "s2d/core/progress.h"
#include "s2d/core/text.h"
#include "s2d/densify/evaluation.h"
#include "training_data.h"
#include "training_internal.h"

namespace s2d {
namespace {
// The losses train::MaskedLoss knows; the config check and its errors list them.
const std::vector<std::string> kLosses = {"l1", "l2", "berhu", "rmse", "rmse_vs_fill"};
const char* const kLossList = "l1, l2, berhu, rmse or rmse_vs_fill";
}  // namespace


void SyntheticDataConfig::Check() const {
  CheckField(num_scenes >= 1, "train.synthetic", "num_scenes", num_scenes, "must be >= 1");
  CheckField(views_per_scene >= 1, "train.synthetic", "views_per_scene", views_per_scene,
             "must be >= 1");
  CheckField(render_width >= 16 && render_width <= 4096, "train.synthetic", "render_width",
             render_width, "must be in [16, 4096]");
  CheckField(render_height >= 16 && render_height <= 4096, "train.synthetic", "render_height",
             render_height, "must be in [16, 4096]");
  CheckField(plain_wall_chance >= 0 && plain_wall_chance <= 1, "train.synthetic",
             "plain_wall_chance", plain_wall_chance, "must be in [0, 1]");
}

void TrainConfig::Check() const {
  model.Check();
  sampler.Check();
  synthetic.Check();
  augment.Check();
  sensor_effects.Check();
  CheckField(!train_data.empty(), "train", "train_data", train_data, "must not be empty");
  CheckField(std::find(kLosses.begin(), kLosses.end(), loss) != kLosses.end(), "train", "loss",
             loss, (std::string("must be ") + kLossList).c_str());
  CheckField(loss != "rmse_vs_fill" || model.HasFillPair(), "train", "loss", loss,
             "needs model.depth_prefill bilateral+delaunay[+minmax] (its baseline is those fills)");
  CheckField(model.output_height == model.input_height &&
                 model.output_width == model.input_width,
             "train", "model.output_height", model.output_height,
             "training needs output size == input size (the ground-truth crop)");
  CheckField(batch_size >= 1, "train", "batch_size", batch_size, "must be >= 1");
  CheckField(epochs >= 1, "train", "epochs", epochs, "must be >= 1");
  CheckField(iterations_per_epoch >= 0, "train", "iterations_per_epoch", iterations_per_epoch,
             "must be >= 0 (0 = one pass over the data)");
  CheckField(learning_rate > 0, "train", "learning_rate", learning_rate, "must be > 0");
  CheckField(lr_decay > 0 && lr_decay <= 1, "train", "lr_decay", lr_decay, "must be in (0, 1]");
  CheckField(lr_step_epochs >= 1, "train", "lr_step_epochs", lr_step_epochs, "must be >= 1");
  CheckField(momentum >= 0 && momentum < 1, "train", "momentum", momentum, "must be in [0, 1)");
  CheckField(weight_decay >= 0, "train", "weight_decay", weight_decay, "must be >= 0");
  CheckField(num_threads >= 1, "train", "num_threads", num_threads, "must be >= 1");
  CheckField(num_loader_threads >= 1, "train", "num_loader_threads", num_loader_threads,
             "must be >= 1");
  CheckField(queue_batches >= 1, "train", "queue_batches", queue_batches, "must be >= 1");
  CheckField(checkpoint_every_iterations >= 0, "train", "checkpoint_every_iterations",
             checkpoint_every_iterations, "must be >= 0");
  CheckField(max_val_frames >= 0, "train", "max_val_frames", max_val_frames, "must be >= 0");
  CheckField(landmark_samples_share >= 0 && landmark_samples_share <= 1, "train",
             "landmark_samples_share", landmark_samples_share, "must be in [0, 1]");
  CheckField(landmark_samples_max_depth_m > 0, "train", "landmark_samples_max_depth_m",
             landmark_samples_max_depth_m, "must be > 0");
  CheckField(landmark_samples_depth == "vo" || landmark_samples_depth == "ground_truth", "train",
             "landmark_samples_depth", landmark_samples_depth, "must be vo or ground_truth");
  CheckField(landmark_samples_share == 0 || !landmark_samples.empty(), "train",
             "landmark_samples_share", landmark_samples_share,
             "needs landmark_samples (the VO keyframes files)");
  CheckField(sensor_edge_margin_px >= 0 && sensor_edge_margin_px <= 64, "train",
             "sensor_edge_margin_px", sensor_edge_margin_px, "must be in 0..64 px");
}

namespace train {

torch::Tensor MaskedLoss(const std::string& kind, const torch::Tensor& pred,
                         const torch::Tensor& target, const torch::Tensor& fill_rmse) {
  const torch::Tensor mask = target > 0;
  if (kind == "rmse" || kind == "rmse_vs_fill") {
    // The metric of s2d eval and the paper's tables: each image's RMSE over
    // its valid pixels, averaged over the images that have any. The 1e-8
    // keeps sqrt's gradient finite at zero error.
    const torch::Tensor valid = mask.to(pred.scalar_type()).flatten(1);
    const torch::Tensor sq = (pred - target).pow(2).flatten(1) * valid;
    const torch::Tensor count = valid.sum(1);
    const torch::Tensor has_pixels = count > 0;
    if (!has_pixels.any().item<bool>()) return (pred * 0).sum();
    const torch::Tensor rmse = (sq.sum(1) / count.clamp_min(1) + 1e-8).sqrt();
    if (kind == "rmse") return rmse.masked_select(has_pixels).mean();
    // The goal is a ratio to the best fill. Unweighted, the images with
    // large errors (few or clustered samples) drown those whose fill is
    // already good (many samples), where the net must still beat it.
    if (!fill_rmse.defined() || fill_rmse.numel() != pred.size(0))
      throw Error("loss rmse_vs_fill needs one fill RMSE per image");
    const torch::Tensor w =
        fill_rmse.to(pred.scalar_type()).clamp_min(1e-3).reciprocal().masked_select(has_pixels);
    return (rmse.masked_select(has_pixels) * w).sum() / w.sum();
  }
  const torch::Tensor diff = (pred - target).masked_select(mask);
  if (diff.numel() == 0) return (pred * 0).sum();  // keeps the graph, gradient 0
  if (kind == "l1") return diff.abs().mean();
  if (kind == "l2") return diff.pow(2).mean();
  if (kind == "berhu") {
    const torch::Tensor abs = diff.abs();
    const double c = 0.2 * abs.max().item<double>();
    if (c <= 0) return abs.mean();
    return torch::where(abs <= c, abs, (diff.pow(2) + c * c) / (2 * c)).mean();
  }
  throw Error("unknown loss '" + kind + "' (" + kLossList + ")");
}

namespace {

class NetCropPredictor : public CropPredictor {
 public:
  NetCropPredictor(net::SparseToDenseNet net) : net_(std::move(net)) {}
  const ModelSpec& spec() const override { return net_->spec(); }
  cv::Mat Predict(const cv::Mat& rgb, const cv::Mat& sparse_m) override {
    torch::InferenceMode guard;
    const ModelSpec& s = spec();
    torch::Tensor x = net::MakeInputTensor(s, rgb, sparse_m);
    const cv::Size size(static_cast<int>(x.size(3)), static_cast<int>(x.size(2)));
    torch::Tensor y = net_->Forward(x, size.height, size.width).contiguous();
    cv::Mat out(size, CV_32F);
    std::memcpy(out.data, y.data_ptr<float>(), sizeof(float) * size.area());
    if (s.depth_scale != 1) out *= 1.0 / s.depth_scale;
    return out;
  }

 private:
  net::SparseToDenseNet net_;
};

torch::Tensor StackInputs(const ModelSpec& spec, const std::vector<Sample>& samples) {
  std::vector<torch::Tensor> xs;
  for (const Sample& s : samples)
    xs.push_back(net::MakeInputTensor(spec, s.rgb, s.sparse, s.prefilled));
  return torch::cat(xs, 0);
}

torch::Tensor StackTargets(const ModelSpec& spec, const std::vector<Sample>& samples) {
  const int h = samples[0].depth.rows, w = samples[0].depth.cols;
  torch::Tensor t = torch::empty({static_cast<int64_t>(samples.size()), 1, h, w});
  float* data = t.data_ptr<float>();
  for (size_t i = 0; i < samples.size(); ++i) {
    cv::Mat d;
    samples[i].depth.convertTo(d, CV_32F, spec.depth_scale);
    if (!d.isContinuous()) d = d.clone();
    std::memcpy(data + i * h * w, d.data, sizeof(float) * h * w);
  }
  return t;
}

double LearningRate(const TrainConfig& c, int epoch0) {
  return c.learning_rate * std::pow(c.lr_decay, epoch0 / c.lr_step_epochs);
}

void SetLearningRate(torch::optim::SGD& opt, double lr) {
  for (auto& group : opt.param_groups())
    static_cast<torch::optim::SGDOptions&>(group.options()).lr(lr);
}

// What must match between a checkpoint and the config resuming it.
std::string Fingerprint(const TrainConfig& c) {
  std::ostringstream s;
  const ModelSpec& m = c.model;
  s << m.modality << "/" << m.encoder_layers << "/" << m.first_layer << "/" << m.decoder << "/"
    << m.input_height << "x" << m.input_width << "/batch" << c.batch_size << "/seed" << c.seed
    << "/ipe" << c.iterations_per_epoch << "/" << c.loss << "/" << c.train_data;
  // Later spec fields, only when set (older checkpoints keep their fingerprint).
  if (m.depth_prefill != "none") s << "/prefill-" << m.depth_prefill;
  if (m.predict_residual) s << "/residual";
  if (m.decoder_skips) s << "/skips";
  if (m.sample_distance) s << "/distance";
  if (m.normalise_depth_to > 0) s << "/relative-" << m.normalise_depth_to;
  if (!c.train_weights.empty()) s << "/weights-" << c.train_weights;
  if (c.sensor_edge_margin_px > 0) s << "/edge-margin-" << c.sensor_edge_margin_px;
  if (c.sensor_effects.probability > 0) s << "/sensor-effects-" << c.sensor_effects.probability;
  if (c.landmark_samples_share > 0)
    s << "/landmarks-" << c.landmark_samples_share << "-" << c.landmark_samples << "-max-"
      << c.landmark_samples_max_depth_m
      << (c.landmark_samples_depth == "vo" ? "" : "-depth-" + c.landmark_samples_depth);
  if (!c.register_depth.empty()) s << "/register-depth-" << c.register_depth;
  if (!c.sequence_camera.empty()) s << "/camera-" << c.sequence_camera;
  return s.str();
}

std::string EpochCsv(const std::vector<EpochRecord>& records) {
  std::ostringstream s;
  s << "epoch,iteration,train_loss,learning_rate,images_per_second,val_rmse,val_mae,val_rel,"
       "val_delta1,val_delta2,val_delta3\n";
  char buf[512];
  for (const EpochRecord& r : records) {
    if (r.validation) {
      const DepthMetrics& v = *r.validation;
      std::snprintf(buf, sizeof(buf), "%d,%lld,%.6f,%.6g,%.3f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n",
                    r.epoch, static_cast<long long>(r.iteration), r.train_loss, r.learning_rate,
                    r.images_per_second, v.rmse, v.mae, v.rel, v.delta1, v.delta2, v.delta3);
    } else {
      std::snprintf(buf, sizeof(buf), "%d,%lld,%.6f,%.6g,%.3f,,,,,,\n", r.epoch,
                    static_cast<long long>(r.iteration), r.train_loss, r.learning_rate,
                    r.images_per_second);
    }
    s << buf;
  }
  return s.str();
}

std::vector<EpochRecord> ParseEpochCsv(const std::string& text) {
  std::vector<EpochRecord> out;
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::vector<std::string> f = Split(line, ',');
    while (f.size() < 11) f.push_back("");
    EpochRecord r;
    r.epoch = std::stoi(f[0]);
    r.iteration = std::stoll(f[1]);
    r.train_loss = std::stod(f[2]);
    r.learning_rate = std::stod(f[3]);
    r.images_per_second = std::stod(f[4]);
    if (!f[5].empty()) {
      DepthMetrics v;
      v.rmse = std::stod(f[5]);
      v.mae = std::stod(f[6]);
      v.rel = std::stod(f[7]);
      v.delta1 = std::stod(f[8]);
      v.delta2 = std::stod(f[9]);
      v.delta3 = std::stod(f[10]);
      r.validation = v;
    }
    out.push_back(r);
  }
  return out;
}

void WriteCurves(const std::string& dir, const std::vector<EpochRecord>& records,
                 const std::vector<std::pair<int64_t, double>>& loss_log) {
  if (!loss_log.empty()) {
    // Iteration losses, smoothed by a running mean over ~2 % of the run.
    PlotSeries raw{"loss", {}, {}}, smooth{"running mean", {}, {}};
    const size_t window = std::max<size_t>(1, loss_log.size() / 50);
    double sum = 0;
    for (size_t i = 0; i < loss_log.size(); ++i) {
      raw.x.push_back(static_cast<double>(loss_log[i].first));
      raw.y.push_back(loss_log[i].second);
      sum += loss_log[i].second;
      if (i >= window) sum -= loss_log[i - window].second;
      smooth.x.push_back(static_cast<double>(loss_log[i].first));
      smooth.y.push_back(sum / std::min(window, i + 1));
    }
    PlotOptions o;
    o.title = "training loss";
    o.x_label = "iteration";
    o.y_label = "loss (network units)";
    WritePlot(JoinPath(dir, "loss.png"), {raw, smooth}, o);
  }
  if (records.empty()) return;
  PlotSeries loss{"train loss", {}, {}}, rmse{"val RMSE (m)", {}, {}},
      mae{"val MAE (m)", {}, {}};
  for (const EpochRecord& r : records) {
    loss.x.push_back(r.epoch);
    loss.y.push_back(r.train_loss);
    if (r.validation) {
      rmse.x.push_back(r.epoch);
      rmse.y.push_back(r.validation->rmse);
      mae.x.push_back(r.epoch);
      mae.y.push_back(r.validation->mae);
    }
  }
  PlotOptions o;
  o.title = "training curves";
  o.x_label = "epoch";
  o.y_label = "loss / metres";
  std::vector<PlotSeries> series = {loss};
  if (!rmse.x.empty()) {
    series.push_back(rmse);
    series.push_back(mae);
  }
  WritePlot(JoinPath(dir, "curves.png"), series, o);
}

struct Validation {
  std::vector<Sample> samples;
};

Validation MakeValidation(const TrainConfig& config, bool verbose) {
  Validation v;
  if (config.val_data.empty()) return v;
  const std::vector<EvalFrame> frames = LoadEvalFrames(
      ResolveDataPath(config, config.val_data), config.max_val_frames, config.num_threads,
      OptionsOfEntry(SequenceOptionsByEntry(config), Trim(config.val_data)));
  for (size_t i = 0; i < frames.size(); ++i) {
    SamplerOptions sampler = config.sampler;
    if (!config.model.UsesDepth()) sampler.num_samples = 0;
    v.samples.push_back(MakeEvalSample(frames[i].rgb, frames[i].depth, config.model, sampler,
                                       MixSeed(12345, i)));
  }
  if (verbose) std::fprintf(stderr, "validation: %zu frames of %s\n", frames.size(),
                            config.val_data.c_str());
  return v;
}

DepthMetrics Validate(net::SparseToDenseNet& net, const ModelSpec& spec, const Validation& v,
                      int batch_size) {
  DepthMetricsAverage average;
  net->eval();
  {
    torch::NoGradGuard no_grad;
    for (size_t i = 0; i < v.samples.size(); i += batch_size) {
      const size_t end = std::min(v.samples.size(), i + batch_size);
      std::vector<Sample> chunk(v.samples.begin() + i, v.samples.begin() + end);
      torch::Tensor y = net->forward(StackInputs(spec, chunk)).contiguous();
      for (size_t k = 0; k < chunk.size(); ++k) {
        cv::Mat pred(chunk[k].depth.size(), CV_32F);
        std::memcpy(pred.data, y[k].data_ptr<float>(), sizeof(float) * pred.total());
        if (spec.depth_scale != 1) pred *= 1.0 / spec.depth_scale;
        average.Add(ComputeDepthMetrics(pred, chunk[k].depth));
      }
    }
  }
  net->train();
  return average.Mean();
}

struct State {
  int64_t iteration = 0;
  double epoch_loss_sum = 0;
  int64_t epoch_loss_count = 0;
  std::vector<EpochRecord> records;
};

void SaveCheckpoint(const std::string& path, net::SparseToDenseNet& net,
                    torch::optim::SGD& opt, const State& state, const std::string& fingerprint) {
  torch::serialize::OutputArchive archive;
  torch::serialize::OutputArchive model_archive, opt_archive;
  net->save(model_archive);
  opt.save(opt_archive);
  archive.write("model", model_archive);
  archive.write("optimizer", opt_archive);
  archive.write("iteration", torch::tensor(state.iteration, torch::kInt64));
  archive.write("epoch_loss_sum", torch::tensor(state.epoch_loss_sum, torch::kFloat64));
  archive.write("epoch_loss_count", torch::tensor(state.epoch_loss_count, torch::kInt64));
  archive.write("torch_rng", at::detail::getDefaultCPUGenerator().get_state());
  archive.write("fingerprint", c10::IValue(fingerprint));
  archive.write("epochs_csv", c10::IValue(EpochCsv(state.records)));
  AtomicWrite(path, [&](const std::string& tmp) { archive.save_to(tmp); });
}

void LoadCheckpoint(const std::string& path, net::SparseToDenseNet& net,
                    torch::optim::SGD* opt, State* state, const std::string& fingerprint) {
  if (!FileExists(path)) throw Error(path + ": no checkpoint to resume from");
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path);
  } catch (const c10::Error& e) {
    throw Error(path + ": not a readable training checkpoint");
  }
  c10::IValue fp;
  archive.read("fingerprint", fp);
  if (!fingerprint.empty() && fp.toStringRef() != fingerprint) {
    throw Error(path + ": checkpoint of another training config (" + fp.toStringRef() +
                ", this config: " + fingerprint + ")");
  }
  torch::serialize::InputArchive model_archive, opt_archive;
  archive.read("model", model_archive);
  net->load(model_archive);
  if (opt == nullptr) return;
  archive.read("optimizer", opt_archive);
  opt->load(opt_archive);
  // A fresh tensor per key: read() into a defined tensor would resize its storage.
  const auto read = [&](const char* key) {
    torch::Tensor t;
    archive.read(key, t);
    return t;
  };
  state->iteration = read("iteration").item<int64_t>();
  state->epoch_loss_sum = read("epoch_loss_sum").item<double>();
  state->epoch_loss_count = read("epoch_loss_count").item<int64_t>();
  const torch::Tensor t = read("torch_rng");
  {
    at::Generator generator = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(generator.mutex());
    generator.set_state(t);
  }
  c10::IValue csv;
  archive.read("epochs_csv", csv);
  state->records = ParseEpochCsv(csv.toStringRef());
}

std::string FormatLoss(double loss, double ips, double lr) {
  char buf[96];
  std::snprintf(buf, sizeof(buf), "loss %.4f  %.2f img/s  lr %.2g", loss, ips, lr);
  return buf;
}

}  // namespace

std::unique_ptr<CropPredictor> CropPredictor::Load(const std::string& model_path,
                                                   int num_threads) {
  torch::set_num_threads(CapThreadCount(std::max(1, num_threads), "num_threads"));
  net::SparseToDenseNet net = net::LoadModelFile(model_path);
  net->PrepareForInference(true, true);
  return std::make_unique<NetCropPredictor>(std::move(net));
}

}  // namespace train

void ExportCheckpoint(const std::string& checkpoint_path, const ModelSpec& spec,
                      const std::string& model_path, bool fp16, const std::string& notes) {
  net::SparseToDenseNet net(spec);
  train::State unused;
  train::LoadCheckpoint(checkpoint_path, net, nullptr, &unused, "");
  net::SaveModelFile(model_path, net, fp16, notes);
}

TrainReport RunTraining(const TrainConfig& config, const TrainOptions& options) {
  using namespace train;
  config.Check();
  const bool verbose = !options.quiet;
  MakeDirectories(options.output_dir);
  const std::string checkpoint_path = JoinPath(options.output_dir, "checkpoint.pt");
  const std::string model_path = JoinPath(options.output_dir, "model.s2dm");
  const std::string csv_path = JoinPath(options.output_dir, "metrics.csv");
  const std::string log_path = JoinPath(options.output_dir, "loss_log.csv");
  const std::string fingerprint = Fingerprint(config);

  torch::set_num_threads(CapThreadCount(config.num_threads, "train.num_threads"));
  torch::manual_seed(static_cast<uint64_t>(config.seed));
  net::SparseToDenseNet net(config.model);
  net->UseFastUpprojForTraining();  // same output and gradients, ~1/3 less compute
  net->train();
  torch::optim::SGD opt(net->parameters(), torch::optim::SGDOptions(config.learning_rate)
                                               .momentum(config.momentum)
                                               .weight_decay(config.weight_decay)
                                               .nesterov(config.nesterov));
  State state;
  if (options.resume) {
    LoadCheckpoint(checkpoint_path, net, &opt, &state, fingerprint);
    if (verbose)
      std::fprintf(stderr, "resumed %s at iteration %lld\n", checkpoint_path.c_str(),
                   static_cast<long long>(state.iteration));
  } else if (!config.init_weights.empty()) {
    net::LoadWeightsFromModelFile(config.init_weights, net);
    if (verbose) std::fprintf(stderr, "initial weights from %s\n", config.init_weights.c_str());
  }

  std::unique_ptr<FrameSource> source = MakeTrainSource(config, verbose);
  const int64_t per_epoch =
      config.iterations_per_epoch > 0
          ? config.iterations_per_epoch
          : std::max<int64_t>(1, static_cast<int64_t>(source->size()) / config.batch_size);
  const int64_t total = per_epoch * config.epochs;
  const Validation validation = MakeValidation(config, verbose);

  // Iteration loss log (for the loss plot); on resume keep the lines up to the checkpoint.
  std::vector<std::pair<int64_t, double>> loss_log;
  if (options.resume && FileExists(log_path)) {
    std::istringstream in(ReadTextFile(log_path));
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      const size_t comma = line.find(',');
      if (comma == std::string::npos) continue;
      const int64_t it = std::stoll(line.substr(0, comma));
      if (it <= state.iteration) loss_log.push_back({it, std::stod(line.substr(comma + 1))});
    }
  }
  std::ofstream log_file(log_path, std::ios::trunc);
  log_file << "iteration,loss\n";
  for (const auto& [it, l] : loss_log) log_file << it << "," << l << "\n";
  log_file.flush();

  TrainReport report;
  report.checkpoint_path = checkpoint_path;
  report.model_path = model_path;
  const int64_t start_iteration = state.iteration;
  int64_t last_checkpoint = state.iteration;
  const auto start = std::chrono::steady_clock::now();
  const auto seconds = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  auto export_model = [&] {
    std::string notes = "s2d train: " + std::to_string(state.iteration) + " iterations, batch " +
                        std::to_string(config.batch_size) + ", seed " +
                        std::to_string(config.seed) + ", data " + config.train_data;
    if (!config.init_weights.empty()) notes += ", initial weights " + config.init_weights;
    net::SaveModelFile(model_path, net, config.fp16_export, notes);
  };

  ProgressBar progress("train", static_cast<size_t>(total));
  if (state.iteration < total) {
    BatchLoader loader(*source, config, state.iteration, config.num_loader_threads,
                       config.queue_batches);
    SetLearningRate(opt, LearningRate(config, static_cast<int>(state.iteration / per_epoch)));
    while (state.iteration < total) {
      if (options.stop && options.stop->load()) break;
      if (options.max_iterations > 0 &&
          state.iteration - start_iteration >= options.max_iterations)
        break;
      const int epoch0 = static_cast<int>(state.iteration / per_epoch);
      const double lr = LearningRate(config, epoch0);
      SetLearningRate(opt, lr);
      Batch batch = loader.Next();
      torch::Tensor x = StackInputs(config.model, batch.samples);
      torch::Tensor target = StackTargets(config.model, batch.samples);
      torch::Tensor pred = net->forward(x);
      torch::Tensor fill_rmse;
      if (config.loss == "rmse_vs_fill") {
        fill_rmse = torch::empty({static_cast<int64_t>(batch.samples.size())}, torch::kFloat64);
        for (size_t i = 0; i < batch.samples.size(); ++i)
          fill_rmse[static_cast<int64_t>(i)] = BetterFillRmse(batch.samples[i]);
      }
      torch::Tensor loss = MaskedLoss(config.loss, pred, target, fill_rmse);
      opt.zero_grad();
      loss.backward();
      opt.step();
      const double loss_value = loss.item<double>();
      if (!std::isfinite(loss_value))
        throw Error("training diverged: loss is " + std::to_string(loss_value) +
                    " at iteration " + std::to_string(state.iteration));
      ++state.iteration;
      state.epoch_loss_sum += loss_value;
      ++state.epoch_loss_count;
      report.iteration_losses.push_back(loss_value);
      loss_log.push_back({state.iteration, loss_value});
      log_file << state.iteration << "," << loss_value << "\n";
      log_file.flush();
      const double ips =
          (state.iteration - start_iteration) * config.batch_size / std::max(1e-9, seconds());
      if (verbose) {
        progress.Update(static_cast<size_t>(state.iteration), FormatLoss(loss_value, ips, lr));
        // Logs (not a terminal) get a line every 20 iterations, not only every 10 %.
        if (!isatty(fileno(stderr)) && state.iteration % 20 == 0) {
          const double eta = (total - state.iteration) * config.batch_size / std::max(1e-9, ips);
          std::fprintf(stderr, "it %lld/%lld epoch %d %s ETA %.0f min (%.0f s elapsed)\n",
                       static_cast<long long>(state.iteration), static_cast<long long>(total),
                       epoch0 + 1, FormatLoss(loss_value, ips, lr).c_str(), eta / 60,
                       seconds());
        }
      }

      if (state.iteration % per_epoch == 0) {
        EpochRecord r;
        r.epoch = epoch0 + 1;
        r.iteration = state.iteration;
        r.train_loss = state.epoch_loss_sum / std::max<int64_t>(1, state.epoch_loss_count);
        r.learning_rate = lr;
        r.images_per_second = ips;
        if (!validation.samples.empty())
          r.validation = Validate(net, config.model, validation, config.batch_size);
        state.records.push_back(r);
        state.epoch_loss_sum = 0;
        state.epoch_loss_count = 0;
        if (verbose && r.validation) {
          std::fprintf(stderr,
                       "\nepoch %d: train loss %.4f, val RMSE %.4f m, REL %.4f, delta1 %.4f\n",
                       r.epoch, r.train_loss, r.validation->rmse, r.validation->rel,
                       r.validation->delta1);
        } else if (verbose) {
          std::fprintf(stderr, "\nepoch %d: train loss %.4f (no validation data)\n", r.epoch,
                       r.train_loss);
        }
        AtomicWriteText(csv_path, EpochCsv(state.records));
        WriteCurves(options.output_dir, state.records, loss_log);
        SaveCheckpoint(checkpoint_path, net, opt, state, fingerprint);
        export_model();
        last_checkpoint = state.iteration;
      } else if (config.checkpoint_every_iterations > 0 &&
                 state.iteration % config.checkpoint_every_iterations == 0) {
        SaveCheckpoint(checkpoint_path, net, opt, state, fingerprint);
        last_checkpoint = state.iteration;
      }
    }
  }
  if (state.iteration != last_checkpoint || !FileExists(checkpoint_path)) {
    SaveCheckpoint(checkpoint_path, net, opt, state, fingerprint);
    WriteCurves(options.output_dir, state.records, loss_log);
  }
  if (state.iteration != last_checkpoint || !FileExists(model_path)) export_model();
  AtomicWriteText(csv_path, EpochCsv(state.records));

  report.iterations = state.iteration;
  report.epochs_done = static_cast<int>(state.iteration / per_epoch);
  report.finished = state.iteration >= total;
  report.interrupted = !report.finished;
  report.last_loss = report.iteration_losses.empty() ? 0 : report.iteration_losses.back();
  report.images_per_second =
      (state.iteration - start_iteration) * config.batch_size / std::max(1e-9, seconds());
  report.epochs = state.records;
  if (verbose) {
    progress.Finish(FormatLoss(report.last_loss, report.images_per_second,
                               LearningRate(config, report.epochs_done)));
  }
  return report;
}

}  // namespace s2d
