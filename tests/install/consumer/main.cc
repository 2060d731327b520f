// Feeds one keyframe (image, pose, landmarks) from "its own SLAM system" to s2d:
// sparse depth -> densify -> dense map -> PLY, then checks the result.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <s2d/densify/depth_predictor.h>
#include <s2d/densify/sparse_depth.h>
#include <s2d/mapping/dense_map.h>
#include <s2d/vo/visual_odometry.h>

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : "consumer_map.ply";
  const s2d::PinholeCamera camera(200, 200, 79.5, 59.5, 160, 120);
  // Landmarks on the plane z = 2 m in front of an identity camera.
  std::vector<Eigen::Vector3d> landmarks;
  for (int i = 0; i < 200; ++i) {
    landmarks.emplace_back(-0.7 + 1.4 * ((i * 37) % 100) / 100.0, -0.5 + 1.0 * ((i * 61) % 100) / 100.0,
                           2.0);
  }
  const Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
  const cv::Mat sparse = s2d::SparseDepthFromPoints(landmarks, world_from_cam, camera);
  cv::Mat rgb(120, 160, CV_8UC3, cv::Scalar(90, 140, 200));

  s2d::DepthPredictorOptions options;
  options.backend = "delaunay";
  auto predictor = s2d::DepthPredictor::Create(options);
  const s2d::DensePrediction dense = predictor->Predict(rgb, sparse);

  // The shipped CNN, found through the installed package, on the same frame:
  // inside the samples' hull it must reproduce the plane too.
  s2d::DepthPredictorOptions cnn_options;
  cnn_options.backend = "cnn";
  cnn_options.model_path = S2D_SHIPPED_MODEL;
  const s2d::DensePrediction cnn = s2d::DepthPredictor::Create(cnn_options)->Predict(rgb, sparse);
  std::vector<float> cnn_errors;
  for (int y = 0; y < cnn.depth.rows; ++y) {
    for (int x = 0; x < cnn.depth.cols; ++x) {
      if (cnn.trusted.at<uint8_t>(y, x)) cnn_errors.push_back(std::abs(cnn.depth.at<float>(y, x) - 2.0f));
    }
  }
  if (cnn_errors.empty()) return 1;
  std::nth_element(cnn_errors.begin(), cnn_errors.begin() + cnn_errors.size() / 2, cnn_errors.end());
  const double cnn_median_error = cnn_errors[cnn_errors.size() / 2];

  s2d::DenseMap map;
  map.AddKeyframe(0, {camera, world_from_cam, rgb, dense.depth, dense.trusted});
  const s2d::PointCloud cloud = map.Cloud();
  s2d::WritePly(out, cloud);
  const s2d::PointCloud back = s2d::ReadPly(out);
  double worst = 0;
  for (const auto& p : back.points) worst = std::max(worst, std::abs(p.z() - 2.0));

  s2d::VisualOdometry vo(camera, s2d::VoConfig{});
  const s2d::TrackResult r = vo.Track(rgb, 0.0);
  std::printf("consumer: %zu map points, max |z - 2| = %.4f m, shipped CNN median |depth - 2| = %.4f m, "
              "VO status %s\n",
              back.size(), worst, cnn_median_error, s2d::TrackStatusName(r.status));
  if (back.size() < 100 || back.size() != cloud.size() || worst > 0.01) return 1;
  if (cnn_median_error > 0.05) return 1;
  return 0;
}
