#pragma once
// Training the Sparse-to-Dense network (`s2d train`): data sources, the paper's
// augmentation, L1 / L2 / berHu losses on valid pixels, SGD with step decay,
// multi-threaded loading, atomic checkpoints with exact resume, per-epoch
// validation into a CSV and a PNG plot. LibTorch stays in densify/src.
#include <atomic>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "s2d/core/metrics.h"
#include "s2d/densify/model_spec.h"
#include "s2d/densify/sparse_depth.h"

namespace s2d {

// The paper's augmentation (Ma & Karaman 2018, Sec. III-C). The same geometric
// transform goes to RGB and depth; depth uses nearest-neighbour interpolation
// (no invented depth values), RGB bilinear.
struct AugmentConfig {
  bool enabled = true;
  double scale_min = 1.0;      // s drawn in [scale_min, scale_max]; depth is divided by s
  double scale_max = 1.5;
  double rotation_deg = 5.0;   // rotation drawn in [-rotation_deg, rotation_deg], degrees
  double jitter_min = 0.6;     // brightness / contrast / saturation factors in [min, max]
  double jitter_max = 1.4;
  double flip_probability = 0.5;  // horizontal flip

  template <class V>
  void VisitFields(V& v) {
    v("enabled", enabled);
    v("scale_min", scale_min);
    v("scale_max", scale_max);
    v("rotation_deg", rotation_deg);
    v("jitter_min", jitter_min);
    v("jitter_max", jitter_max);
    v("flip_probability", flip_probability);
  }
  void Check() const;
};

// Kinect-like sensor effects for synthetic training frames (real frames have
// their own): with `probability` per draw, each effect below that is on is
// applied to the rendered frame before the paper's augmentation. They come
// from a random stream of their own, so probability 0 leaves training as it was.
struct SensorEffectsConfig {
  double probability = 0;
  double motion_blur_max_px = 8;   // linear blur, random direction, length U[0, max] px
  int jpeg_quality_min = 40;       // JPEG re-encoding at quality U[min, 95] (0 = off)
  double vignetting_max = 0.4;     // gain 1 - k (r / r_corner)^2, k in U[0, max]
  int misregistration_max_px = 3;  // depth shifted against colour by up to this, px
  bool depth_quantisation = true;  // disparity in 1/8 px steps (585 px x 7.5 cm at 640 px)
  int dark_hole_intensity = 20;    // depth dropped where every channel is below it (0 = off)

  template <class V>
  void VisitFields(V& v) {
    v("probability", probability);
    v("motion_blur_max_px", motion_blur_max_px);
    v("jpeg_quality_min", jpeg_quality_min);
    v("vignetting_max", vignetting_max);
    v("misregistration_max_px", misregistration_max_px);
    v("depth_quantisation", depth_quantisation);
    v("dark_hole_intensity", dark_hole_intensity);
  }
  void Check() const;
};

// On-the-fly synthetic data (core/synthetic.h): a pool of random views of
// random procedural rooms, rendered once and kept in memory, then augmented and
// re-sampled every time they are drawn.
struct SyntheticDataConfig {
  int seed = 1000;             // first scene seed; scene k uses seed + k
  int num_scenes = 60;         // distinct random rooms in the pool
  int views_per_scene = 40;    // random camera poses per room
  int render_width = 320;      // px (NYU Kinect intrinsics resized to this size)
  int render_height = 240;     // px
  double plain_wall_chance = 0;  // each wall and ceiling one flat colour (SynthConfig)

  template <class V>
  void VisitFields(V& v) {
    v("seed", seed);
    v("num_scenes", num_scenes);
    v("views_per_scene", views_per_scene);
    v("render_width", render_width);
    v("render_height", render_height);
    v("plain_wall_chance", plain_wall_chance);
  }
  void Check() const;
};

struct TrainConfig {
  ModelSpec model;          // architecture + preprocessing (saved into the model file)
  SamplerOptions sampler;   // sparse samples drawn on the final crop
  // Training data: comma-separated list of sources. "synthetic" = on the fly
  // (see `synthetic`); any other entry is a folder OpenSequence() reads (TUM,
  // frame layout, NYU HDF5, ...) or a folder of such folders (nyudepthv2/train).
  // A folder may end in a frame range, `kitchen_sequence[0:350]` (OpenSequence),
  // to train on one part of a sequence and test on another.
  std::string train_data = "synthetic";
  // Share of the training draws per train_data entry, comma-separated, in the
  // same order ("0.5, 0.5"); "" = in proportion to the entries' frame counts.
  std::string train_weights;
  // Folder that relative sequence folders in train_data and val_data are taken
  // from ("" = the working directory), so a recipe names its data the same way
  // on every machine (`s2d train --data-root`).
  std::string data_root;
  // Sequences whose depth images come from a camera of their own, not
  // registered to the colour images (kitchen_sequence, 7-Scenes): each
  // frame's depth is projected into the colour camera, as `s2d vo
  // --register-depth` does. "<entry>=fx,fy,cx,cy,x,y,z; ..." gives the depth
  // camera's intrinsics and where the colour camera sits in its frame
  // (metres); sequence_camera "<entry>=fx,fy,cx,cy; ..." overrides an entry's
  // intrinsics (with register_depth: the colour camera's, as --camera). An
  // entry is one of train_data's or val_data, written as there; ';' separates
  // the entries because the numbers take the commas.
  std::string register_depth;
  std::string sequence_camera;
  SyntheticDataConfig synthetic;
  // Frames from sequence folders (real sensors): the loss ignores ground truth
  // within this many pixels (of the network input) of a depth edge or hole.
  // Where colour and depth are not registered (kitchen_sequence, 7-Scenes: a
  // few pixels at room depth), the depth edge there is off the colour edge,
  // and a net trained on it learns to distrust colour edges. The samples are
  // still drawn there. 0 = off.
  int sensor_edge_margin_px = 0;
  SensorEffectsConfig sensor_effects;  // synthetic frames only
  // The VO's own landmarks as samples: "<train_data entry>=<keyframes.txt>, ..."
  // where the file is what `s2d vo <that entry> -o <dir>` wrote (frame indices
  // are the entry's; an entry may be named more than once, e.g. VO runs with
  // other seeds). A draw of a frame with VO keyframes takes one of them as its
  // samples with probability landmark_samples_share, instead of the sampler's.
  // They are the landmarks' reprojected depth with its triangulation noise;
  // the keyframe's median ratio to the ground truth at those pixels takes out
  // the VO's scale (as evalmap's GT-pose runs do), so the net learns the
  // noise, not the VO's scale drift. The samples move with the augmentation.
  std::string landmark_samples;
  double landmark_samples_share = 0;
  // Landmarks deeper than this (in metres, after the median ratio) are not
  // samples: the app drops them too (mapping.max_depth_m).
  double landmark_samples_max_depth_m = 10;
  // "vo": the landmarks' own depth, as above. "ground_truth": only their
  // pixels; each sample takes the ground-truth depth under it (landmarks over
  // holes dropped), so the net sees where the VO finds corners without the
  // triangulation noise, as `s2d eval --sampler orb` gives it exact depth.
  std::string landmark_samples_depth = "vo";
  bool LandmarkSamplesTakeGroundTruthDepth() const {
    return landmark_samples_depth == "ground_truth";
  }
  // Fine-tuning: start from this model file's weights instead of a random
  // init (e.g. the shipped synthetic model, then train on NYU). Its
  // architecture and depth_scale must match `model`, except that a model
  // without sample_distance may start one with it (the new channel's first
  // weights are zero). A relative path is taken from the working directory
  // (`s2d train` also looks in the repository, like densemap's model_path).
  // Ignored on --resume (the checkpoint has the weights); "" = random init.
  std::string init_weights;
  // Validation data: "synthetic:<seed>:<frames>" (a hold-out of random views of
  // rooms not used for training) or a sequence folder (a frame range allowed);
  // "" = no validation.
  std::string val_data = "synthetic:900000:48";
  int max_val_frames = 48;    // cap on validation frames (evenly spaced), 0 = all
  AugmentConfig augment;

  // "l1", "l2", "berhu" (c = 0.2 max |error| in the batch), "rmse" (mean of
  // per-image RMSE: the evaluation metric itself) or "rmse_vs_fill" (each
  // image's RMSE weighed by 1 / its better fill's, bilateral or Delaunay, so
  // that an image whose fill is already good counts as much as one whose fill
  // is poor, as in the ratio to the best fill; needs a bilateral+delaunay
  // depth_prefill).
  std::string loss = "l1";
  int batch_size = 8;         // images per SGD step
  int epochs = 20;
  // Iterations per epoch; 0 = one pass over the (finite) training frames.
  int iterations_per_epoch = 500;
  double learning_rate = 0.01;
  double lr_decay = 0.2;        // multiplied every lr_step_epochs
  int lr_step_epochs = 5;
  double momentum = 0.9;
  double weight_decay = 1e-4;
  bool nesterov = false;        // the paper's Lua code uses Nesterov; the PyTorch one not

  int num_threads = 2;          // LibTorch intra-op threads
  int num_loader_threads = 1;   // data producer threads
  int queue_batches = 4;        // bounded queue of prepared batches
  int checkpoint_every_iterations = 100;  // also at every epoch end; 0 = epoch end only
  int seed = 1;                 // network init, augmentation and sampling seeds
  bool fp16_export = true;      // model file stored as fp16 (half the size)

  template <class V>
  void VisitFields(V& v) {
    v("model", model);
    v("sampler", sampler);
    v("train_data", train_data);
    v("train_weights", train_weights);
    v("data_root", data_root);
    v("register_depth", register_depth);
    v("sequence_camera", sequence_camera);
    v("synthetic", synthetic);
    v("sensor_edge_margin_px", sensor_edge_margin_px);
    v("sensor_effects", sensor_effects);
    v("landmark_samples", landmark_samples);
    v("landmark_samples_share", landmark_samples_share);
    v("landmark_samples_max_depth_m", landmark_samples_max_depth_m);
    v("landmark_samples_depth", landmark_samples_depth);
    v("init_weights", init_weights);
    v("val_data", val_data);
    v("max_val_frames", max_val_frames);
    v("augment", augment);
    v("loss", loss);
    v("batch_size", batch_size);
    v("epochs", epochs);
    v("iterations_per_epoch", iterations_per_epoch);
    v("learning_rate", learning_rate);
    v("lr_decay", lr_decay);
    v("lr_step_epochs", lr_step_epochs);
    v("momentum", momentum);
    v("weight_decay", weight_decay);
    v("nesterov", nesterov);
    v("num_threads", num_threads);
    v("num_loader_threads", num_loader_threads);
    v("queue_batches", queue_batches);
    v("checkpoint_every_iterations", checkpoint_every_iterations);
    v("seed", seed);
    v("fp16_export", fp16_export);
  }
  void Check() const;  // throws s2d::Error naming the bad field and value
};

struct TrainOptions {
  std::string output_dir = "train_out";  // checkpoint.pt, model.s2dm, metrics.csv, curves.png
  bool resume = false;                   // continue from output_dir/checkpoint.pt
  // Set (e.g. by a SIGINT handler) to stop after the current iteration with a
  // checkpoint. Not owned.
  const std::atomic<bool>* stop = nullptr;
  // Stop after this many iterations in this call (0 = run to the end); tests.
  int64_t max_iterations = 0;
  bool quiet = false;  // no progress line
};

struct EpochRecord {
  int epoch = 0;            // 1-based
  int64_t iteration = 0;    // global iterations done at its end
  double train_loss = 0;    // mean over the epoch
  double learning_rate = 0;
  double images_per_second = 0;
  // The validation set's metrics (rmse, mae, rel, delta1..3 are kept in the
  // CSV); empty when the config has no val_data.
  std::optional<DepthMetrics> validation;
};

struct TrainReport {
  int64_t iterations = 0;           // global iterations done
  int epochs_done = 0;              // complete epochs
  bool finished = false;            // all epochs done
  bool interrupted = false;         // stopped by TrainOptions::stop / max_iterations
  double last_loss = 0;             // loss of the last iteration
  double images_per_second = 0;     // in this call
  std::vector<double> iteration_losses;  // every iteration of this call
  std::vector<EpochRecord> epochs;  // all epochs so far (from the CSV on resume)
  std::string model_path;           // exported model file
  std::string checkpoint_path;
};

// Runs (or resumes) training. Throws s2d::Error on bad config or data, or when
// resuming without a checkpoint / with a checkpoint of another config.
TrainReport RunTraining(const TrainConfig& config, const TrainOptions& options);

// `s2d train --pack`: the frames `config` trains on, un-augmented, resized to
// model.resize_height, with their ground-truth depth and the VO landmark sets
// of TrainConfig::landmark_samples (already in metres), plus the config as
// text, in one file for scripts/train_gpu.py, which augments, samples, fills
// and trains on an accelerator. Format: docs/gpu_training.md. Atomic.
struct PackOptions {
  std::string path;
  // 0 = every frame; else this many distinct ones: those with VO landmarks
  // first, then drawn as training draws them.
  int max_frames = 0;
  int jpeg_quality = 95;  // colour as JPEG of this quality; 0 = lossless PNG (3.5x the bytes)
  bool verbose = true;    // progress on stderr
};
struct PackReport {
  int frames = 0;
  int sensor_frames = 0;  // from sequence folders (the rest rendered)
  int landmark_sets = 0;  // VO keyframes' landmark sets written
  size_t bytes = 0;
};
PackReport WriteTrainingPack(const TrainConfig& config, const PackOptions& options);

// Converts a training checkpoint into a model file (fp16 optional).
void ExportCheckpoint(const std::string& checkpoint_path, const ModelSpec& spec,
                      const std::string& model_path, bool fp16, const std::string& notes);

}  // namespace s2d
