#pragma once
// Sparse depth: from 3D landmarks (a VO map) or sampled from dense depth
// (training, evaluation, LiDAR-like patterns). Depth images are CV_32F metres,
// 0 = no sample.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "s2d/core/camera.h"

namespace s2d {

// Projects world points into `camera` (at the camera's own width x height: pass
// camera.Resized(...) / Cropped(...) for another target resolution). Points
// behind the camera or outside the image are dropped; where several points land
// on one pixel (rounded to the nearest pixel centre) the nearest one wins.
// Returns CV_32F metres (z in the camera frame), 0 = no point.
cv::Mat SparseDepthFromPoints(const std::vector<Eigen::Vector3d>& points_in_world,
                              const Eigen::Isometry3d& world_from_cam,
                              const PinholeCamera& camera);

struct SamplerOptions {
  // "uniform": Bernoulli per valid pixel with p = m / n_valid (the paper).
  // "exact":   exactly m valid pixels drawn uniformly without replacement.
  // "orb":     the m strongest ORB (FAST) keypoints with valid depth, as a VO
  //            would have landmarks; they cluster on the strongest texture.
  // "vo":      ORB keypoints spread by the VO's 8x6 bucketing grid: each cell
  //            keeps its strongest corners, up to an even share of m, so
  //            samples cover every textured part of the frame and none of the
  //            textureless walls (what s2d's VO gives the densifier).
  // "edge":    the authors' sim_stereo idea: m valid pixels with the largest Sobel
  //            magnitude of the blurred grey image.
  // "lidar":   lidar_beams evenly spaced scan lines, m samples spread over them.
  // A '+'-joined list ("uniform+orb+vo", training) draws one of them per frame,
  // each equally likely.
  std::string method = "uniform";
  int num_samples = 200;         // m (expected or exact number of samples)
  // > num_samples: m is drawn per frame, log-uniformly in [num_samples,
  // num_samples_max] (training on every density the app produces); 0 = fixed m.
  int num_samples_max = 0;
  int lidar_beams = 64;          // number of scan lines for "lidar"
  double depth_noise_std_m = 0;  // additive Gaussian depth noise (m), any method; 0 = none
  // Multiplicative Gaussian noise, std as a fraction of the depth (triangulated
  // landmarks err in proportion to depth); any method; 0 = none.
  double depth_noise_rel = 0;

  template <class V>
  void VisitFields(V& v) {
    v("method", method);
    v("num_samples", num_samples);
    v("num_samples_max", num_samples_max);
    v("lidar_beams", lidar_beams);
    v("depth_noise_std_m", depth_noise_std_m);
    v("depth_noise_rel", depth_noise_rel);
  }
  void Check() const;  // throws s2d::Error naming the bad field
  std::vector<std::string> Methods() const;  // the '+'-joined list, split
};

// Names of the sampler methods, for --help and errors.
std::vector<std::string> SamplerMethods();

// Samples sparse depth from dense `depth_m` (CV_32F metres, valid = > 0). `rgb`
// (CV_8UC3 RGB, same size) is needed for "orb" and "edge", ignored otherwise.
// Seeded and deterministic: the same inputs and seed give the same output.
// Only valid pixels are sampled; noisy samples are kept > 0.
cv::Mat SampleSparseDepth(const cv::Mat& depth_m, const cv::Mat& rgb,
                          const SamplerOptions& options, uint64_t seed);

// Number of non-zero pixels of a CV_32F sparse depth image.
int CountSamples(const cv::Mat& sparse_m);

// For each sample (an image pixel and its depth > 0): true when its depth
// differs by more than `tolerance` (|log(z / z_n)| > log(1 + tolerance)) from
// every one of its `neighbours` nearest samples in the image. Such a sample is
// a wrong triangulation, or the one sample of a surface (a far wall seen
// through a gap): the caller decides with what else it knows (the VO: how many
// keyframes saw the landmark). All false with fewer than neighbours + 1
// samples. Throws s2d::Error on mismatched sizes or neighbours < 1,
// tolerance <= 0.
std::vector<bool> IsolatedSamples(const std::vector<Eigen::Vector2d>& pixels,
                                  const std::vector<double>& depths, int neighbours,
                                  double tolerance);

}  // namespace s2d
