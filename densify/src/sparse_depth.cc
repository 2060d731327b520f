#include "s2d/densify/sparse_depth.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <tuple>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "s2d/core/config.h"
#include "s2d/core/error.h"
#include "s2d/core/text.h"

namespace s2d {
namespace {

// std::mt19937_64 is fully specified by the standard; the std distributions are
// not, so uniforms and normals are derived here to be identical on every platform.
class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }  // [0, 1)
  uint64_t Below(uint64_t n) { return static_cast<uint64_t>(Uniform() * n); }     // [0, n)
  double Normal() {  // Box-Muller
    const double u1 = 1.0 - Uniform();  // (0, 1]
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }

 private:
  std::mt19937_64 engine_;
};

void CheckDepth(const cv::Mat& depth_m) {
  Require(!depth_m.empty(), "SampleSparseDepth: the depth image is empty");
  Require(depth_m.type() == CV_32FC1,
          "SampleSparseDepth: depth must be CV_32F metres, got type " +
              std::to_string(depth_m.type()));
}

void CheckRgb(const cv::Mat& rgb, const cv::Mat& depth_m, const std::string& method) {
  Require(!rgb.empty(), "SampleSparseDepth: sampler '" + method + "' needs the rgb image");
  Require(rgb.type() == CV_8UC3, "SampleSparseDepth: rgb must be CV_8UC3, got type " +
                                     std::to_string(rgb.type()));
  Require(rgb.size() == depth_m.size(),
          "SampleSparseDepth: rgb is " + std::to_string(rgb.cols) + "x" +
              std::to_string(rgb.rows) + " but depth is " + std::to_string(depth_m.cols) +
              "x" + std::to_string(depth_m.rows));
}

inline bool Valid(float d) { return d > 0 && std::isfinite(d); }

std::vector<int> ValidIndices(const cv::Mat& depth_m) {
  std::vector<int> indices;
  for (int r = 0; r < depth_m.rows; ++r) {
    const float* p = depth_m.ptr<float>(r);
    for (int c = 0; c < depth_m.cols; ++c)
      if (Valid(p[c])) indices.push_back(r * depth_m.cols + c);
  }
  return indices;
}

// Copies depth at the given pixel indices into an otherwise empty image.
cv::Mat KeepIndices(const cv::Mat& depth_m, const std::vector<int>& indices) {
  cv::Mat sparse = cv::Mat::zeros(depth_m.size(), CV_32F);
  for (int i : indices) {
    const int r = i / depth_m.cols, c = i % depth_m.cols;
    sparse.at<float>(r, c) = depth_m.at<float>(r, c);
  }
  return sparse;
}

cv::Mat SampleUniform(const cv::Mat& depth_m, int m, Rng& rng) {
  const std::vector<int> valid = ValidIndices(depth_m);
  cv::Mat sparse = cv::Mat::zeros(depth_m.size(), CV_32F);
  if (valid.empty()) return sparse;
  const double p = std::min(1.0, static_cast<double>(m) / valid.size());
  std::vector<int> keep;
  for (int i : valid)
    if (rng.Uniform() < p) keep.push_back(i);
  return KeepIndices(depth_m, keep);
}

cv::Mat SampleExact(const cv::Mat& depth_m, int m, Rng& rng) {
  std::vector<int> valid = ValidIndices(depth_m);
  const size_t k = std::min<size_t>(m, valid.size());
  // Partial Fisher-Yates: the first k entries are a uniform k-subset.
  for (size_t i = 0; i < k; ++i) std::swap(valid[i], valid[i + rng.Below(valid.size() - i)]);
  valid.resize(k);
  return KeepIndices(depth_m, valid);
}

// The m highest-scoring (score, index) pairs; ties broken by a seeded random
// key so the choice among equal scores is unbiased yet deterministic.
std::vector<std::pair<double, int>> Strongest(const std::vector<std::pair<double, int>>& scored,
                                              int m, Rng& rng) {
  std::vector<std::tuple<double, double, int>> keyed;
  keyed.reserve(scored.size());
  for (const auto& [score, index] : scored) keyed.emplace_back(score, rng.Uniform(), index);
  const size_t k = std::min<size_t>(m, keyed.size());
  std::partial_sort(keyed.begin(), keyed.begin() + k, keyed.end(),
                    [](const auto& a, const auto& b) {
                      if (std::get<0>(a) != std::get<0>(b)) return std::get<0>(a) > std::get<0>(b);
                      return std::get<1>(a) < std::get<1>(b);
                    });
  std::vector<std::pair<double, int>> best;
  for (size_t i = 0; i < k; ++i) best.emplace_back(std::get<0>(keyed[i]), std::get<2>(keyed[i]));
  return best;
}

// The same, pixel indices only.
std::vector<int> TopScoring(const std::vector<std::pair<double, int>>& scored, int m, Rng& rng) {
  std::vector<int> indices;
  for (const auto& [score, index] : Strongest(scored, m, rng)) indices.push_back(index);
  return indices;
}

constexpr int kOrbMinSide = 32;

// ORB keypoints on valid depth, one per pixel: (response, pixel index).
std::vector<std::pair<double, int>> DetectWithDepth(const cv::Mat& depth_m, const cv::Mat& rgb,
                                                    const cv::Ptr<cv::ORB>& orb) {
  cv::Mat grey;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  std::vector<cv::KeyPoint> keypoints;
  orb->detect(grey, keypoints);
  std::vector<std::pair<double, int>> scored;
  std::vector<char> seen(depth_m.total(), 0);
  for (const cv::KeyPoint& kp : keypoints) {
    const int c = static_cast<int>(std::lround(kp.pt.x));
    const int r = static_cast<int>(std::lround(kp.pt.y));
    if (r < 0 || c < 0 || r >= depth_m.rows || c >= depth_m.cols) continue;
    const int index = r * depth_m.cols + c;
    if (seen[index] || !Valid(depth_m.at<float>(r, c))) continue;
    seen[index] = 1;
    scored.emplace_back(kp.response, index);
  }
  return scored;
}

cv::Mat SampleOrb(const cv::Mat& depth_m, const cv::Mat& rgb, int m, Rng& rng) {
  // Ask for more keypoints than m: some land on pixels without depth.
  const auto orb = cv::ORB::create(std::max(4 * m, 500), 1.2f, 8, 15, 0, 2,
                                   cv::ORB::HARRIS_SCORE, 31, 10);
  return KeepIndices(depth_m, TopScoring(DetectWithDepth(depth_m, rgb, orb), m, rng));
}

// The VO's bucketing (VoOptions::bucket_cols x bucket_rows): the strongest
// keypoints of each cell, at most an even share of m per cell, then the
// strongest of those if fewer cells have texture than the share assumes.
constexpr int kVoBucketCols = 8, kVoBucketRows = 6;

cv::Mat SampleVoLike(const cv::Mat& depth_m, const cv::Mat& rgb, int m, Rng& rng) {
  const auto orb = cv::ORB::create(std::max(6 * m, 1000), 1.2f, 4, 15, 0, 2,
                                   cv::ORB::FAST_SCORE, 31, 12);
  const int cells = kVoBucketCols * kVoBucketRows;
  std::vector<std::vector<std::pair<double, int>>> per_cell(cells);
  for (const auto& [score, index] : DetectWithDepth(depth_m, rgb, orb)) {
    const int r = index / depth_m.cols, c = index % depth_m.cols;
    const int cell = std::min(kVoBucketRows - 1, r * kVoBucketRows / depth_m.rows) * kVoBucketCols +
                     std::min(kVoBucketCols - 1, c * kVoBucketCols / depth_m.cols);
    per_cell[cell].emplace_back(score, index);
  }
  const int share = std::max(1, (m + cells - 1) / cells);
  std::vector<std::pair<double, int>> kept;
  for (const auto& cell : per_cell) {
    const auto best = Strongest(cell, share, rng);
    kept.insert(kept.end(), best.begin(), best.end());
  }
  // Among the kept, the strongest m: a cell's weak corners lose to others' strong ones.
  return KeepIndices(depth_m, TopScoring(kept, m, rng));
}

cv::Mat SampleEdge(const cv::Mat& depth_m, const cv::Mat& rgb, int m, Rng& rng) {
  cv::Mat grey, blurred, gx, gy, magnitude;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  cv::GaussianBlur(grey, blurred, cv::Size(5, 5), 0);
  cv::Sobel(blurred, gx, CV_32F, 1, 0, 5);
  cv::Sobel(blurred, gy, CV_32F, 0, 1, 5);
  cv::magnitude(gx, gy, magnitude);
  std::vector<std::pair<double, int>> scored;
  for (int i : ValidIndices(depth_m))
    scored.emplace_back(magnitude.at<float>(i / depth_m.cols, i % depth_m.cols), i);
  return KeepIndices(depth_m, TopScoring(scored, m, rng));
}

// Evenly spaced scan lines (rows), each sampled at evenly spaced columns with a
// random phase, about m samples in all before invalid pixels are dropped.
cv::Mat SampleLidar(const cv::Mat& depth_m, int m, int beams, Rng& rng) {
  beams = std::min(beams, depth_m.rows);
  const int per_beam = std::max(1, (m + beams - 1) / beams);
  const double step = static_cast<double>(depth_m.cols) / per_beam;
  std::vector<int> keep;
  for (int b = 0; b < beams && static_cast<int>(keep.size()) < m; ++b) {
    const int r = std::min(depth_m.rows - 1,
                           static_cast<int>((b + 0.5) * depth_m.rows / beams));
    const double phase = rng.Uniform() * step;
    for (int j = 0; j < per_beam; ++j) {
      const int c = std::min(depth_m.cols - 1, static_cast<int>(phase + j * step));
      if (Valid(depth_m.at<float>(r, c))) keep.push_back(r * depth_m.cols + c);
    }
  }
  return KeepIndices(depth_m, keep);
}

}  // namespace

std::vector<std::string> SamplerMethods() {
  return {"uniform", "exact", "orb", "vo", "edge", "lidar"};
}

std::vector<std::string> SamplerOptions::Methods() const { return Split(method, '+'); }

void SamplerOptions::Check() const {
  const auto known = SamplerMethods();
  for (const std::string& m : Methods()) {
    CheckField(std::find(known.begin(), known.end(), m) != known.end(), "sampler", "method",
               method, ("unknown method '" + m +
                        "' (uniform, exact, orb, vo, edge, lidar, or a '+'-joined list)").c_str());
  }
  CheckField(num_samples >= 0, "sampler", "num_samples", num_samples, "must be >= 0");
  CheckField(num_samples_max == 0 || num_samples_max >= num_samples, "sampler",
             "num_samples_max", num_samples_max, "must be 0 (fixed count) or >= num_samples");
  CheckField(num_samples_max == 0 || num_samples >= 1, "sampler", "num_samples", num_samples,
             "must be >= 1 when num_samples_max draws the count");
  CheckField(depth_noise_rel >= 0 && depth_noise_rel < 1, "sampler", "depth_noise_rel",
             depth_noise_rel, "must be in [0, 1)");
  CheckField(lidar_beams >= 1, "sampler", "lidar_beams", lidar_beams, "must be >= 1");
  CheckField(depth_noise_std_m >= 0 && std::isfinite(depth_noise_std_m), "sampler",
             "depth_noise_std_m", depth_noise_std_m, "must be finite and >= 0");
}

cv::Mat SparseDepthFromPoints(const std::vector<Eigen::Vector3d>& points_in_world,
                              const Eigen::Isometry3d& world_from_cam,
                              const PinholeCamera& camera) {
  Require(camera.IsValid(), "SparseDepthFromPoints: invalid camera " + camera.ToString());
  cv::Mat sparse = cv::Mat::zeros(camera.height(), camera.width(), CV_32F);
  const Eigen::Isometry3d cam_from_world = world_from_cam.inverse();
  for (const Eigen::Vector3d& point_in_world : points_in_world) {
    const Eigen::Vector3d point_in_cam = cam_from_world * point_in_world;
    Eigen::Vector2d pixel;
    if (!(point_in_cam.z() > 0) || !camera.Project(point_in_cam, &pixel)) continue;
    if (!pixel.allFinite()) continue;
    const long c = std::lround(pixel.x()), r = std::lround(pixel.y());
    if (r < 0 || c < 0 || r >= camera.height() || c >= camera.width()) continue;
    float& d = sparse.at<float>(static_cast<int>(r), static_cast<int>(c));
    const float z = static_cast<float>(point_in_cam.z());
    if (d == 0 || z < d) d = z;  // nearest point wins (occlusion)
  }
  return sparse;
}

cv::Mat SampleSparseDepth(const cv::Mat& depth_m, const cv::Mat& rgb,
                          const SamplerOptions& options, uint64_t seed) {
  options.Check();
  CheckDepth(depth_m);
  const cv::Mat depth = depth_m.isContinuous() ? depth_m : depth_m.clone();
  Rng rng(seed);
  const std::vector<std::string> methods = options.Methods();
  const std::string& method = methods.size() == 1 ? methods[0] : methods[rng.Below(methods.size())];
  int m = options.num_samples;
  if (options.num_samples_max > options.num_samples) {
    const double lo = std::log(options.num_samples), hi = std::log(options.num_samples_max);
    m = static_cast<int>(std::lround(std::exp(lo + (hi - lo) * rng.Uniform())));
  }
  cv::Mat sparse;
  if (method == "uniform") {
    sparse = SampleUniform(depth, m, rng);
  } else if (method == "exact") {
    sparse = SampleExact(depth, m, rng);
  } else if (method == "orb" || method == "vo") {
    CheckRgb(rgb, depth, method);
    // ORB detects nothing within its 31-px patch of the border (and OpenCV
    // asserts on a frame smaller than that).
    if (m > 0 && (depth.cols < kOrbMinSide || depth.rows < kOrbMinSide)) {
      throw Error("sampler " + method + ": the " + std::to_string(depth.cols) + "x" +
                  std::to_string(depth.rows) + " frame is smaller than ORB's " +
                  std::to_string(kOrbMinSide) + "-px patch; use the uniform sampler");
    }
    if (m == 0) {
      sparse = cv::Mat::zeros(depth.size(), CV_32F);
    } else {
      sparse = method == "orb" ? SampleOrb(depth, rgb, m, rng) : SampleVoLike(depth, rgb, m, rng);
    }
  } else if (method == "edge") {
    CheckRgb(rgb, depth, method);
    sparse = SampleEdge(depth, rgb, m, rng);
  } else {  // "lidar"
    sparse = m > 0 ? SampleLidar(depth, m, options.lidar_beams, rng)
                   : cv::Mat::zeros(depth.size(), CV_32F);
  }
  if (options.depth_noise_std_m > 0 || options.depth_noise_rel > 0) {
    // Noise keeps a sample a sample: clamp to a small positive depth.
    for (int r = 0; r < sparse.rows; ++r) {
      float* p = sparse.ptr<float>(r);
      for (int c = 0; c < sparse.cols; ++c) {
        if (!(p[c] > 0)) continue;
        double d = p[c];
        if (options.depth_noise_rel > 0) d *= 1.0 + options.depth_noise_rel * rng.Normal();
        if (options.depth_noise_std_m > 0) d += options.depth_noise_std_m * rng.Normal();
        p[c] = std::max(1e-3f, static_cast<float>(d));
      }
    }
  }
  return sparse;
}

int CountSamples(const cv::Mat& sparse_m) {
  Require(sparse_m.type() == CV_32FC1, "CountSamples: sparse depth must be CV_32F");
  return cv::countNonZero(sparse_m > 0);
}

std::vector<bool> IsolatedSamples(const std::vector<Eigen::Vector2d>& pixels,
                                  const std::vector<double>& depths, int neighbours,
                                  double tolerance) {
  Require(pixels.size() == depths.size(), "IsolatedSamples: as many pixels as depths needed");
  Require(neighbours >= 1 && tolerance > 0,
          "IsolatedSamples: neighbours must be >= 1 and tolerance > 0");
  const size_t n = pixels.size(), k = static_cast<size_t>(neighbours);
  std::vector<double> log_depth(n);
  for (size_t i = 0; i < n; ++i) {
    Require(depths[i] > 0, "IsolatedSamples: depths must be > 0");
    log_depth[i] = std::log(depths[i]);
  }
  std::vector<bool> isolated(n, false);
  if (n <= k) return isolated;
  const double max_log_step = std::log1p(tolerance);
  // Brute force over a few hundred samples per keyframe, keeping the k nearest
  // in a small sorted array (k is a handful): about a millisecond at 600.
  std::vector<std::pair<double, size_t>> nearest;  // squared px, index; ascending
  nearest.reserve(k + 1);
  for (size_t i = 0; i < n; ++i) {
    nearest.clear();
    for (size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      const double d2 = (pixels[j] - pixels[i]).squaredNorm();
      if (nearest.size() == k && d2 >= nearest.back().first) continue;
      auto at = std::upper_bound(nearest.begin(), nearest.end(), d2,
                                 [](double d, const auto& e) { return d < e.first; });
      nearest.insert(at, {d2, j});
      if (nearest.size() > k) nearest.pop_back();
    }
    isolated[i] = std::none_of(nearest.begin(), nearest.end(), [&](const auto& e) {
      return std::abs(log_depth[e.second] - log_depth[i]) <= max_log_step;
    });
  }
  return isolated;
}

}  // namespace s2d
