// A SLAM system's side of s2d::DenseMapper (docs/embedding.md shows this file):
// keyframes in from the tracking thread, refined poses after bundle adjustment,
// a dense map out. The "SLAM system" here is a camera sliding along a wall 2 m
// away (z = 2) whose landmarks lie on that wall.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <s2d/mapping/dense_mapper.h>

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : "dense_map";  // a folder
  const s2d::PinholeCamera camera(200, 200, 79.5, 59.5, 160, 120);  // fx fy cx cy w h

  s2d::DenseMapperOptions options;
  options.densify.backend = "delaunay";  // or "cnn" with options.densify.model_path = S2D_SHIPPED_MODEL
  options.mapping.voxel_size_m = 0.02;
  options.queue_capacity = 4;
  options.when_full = "block";           // tracking waits; "drop_oldest" / "reject" never block
  s2d::DenseMapper mapper(camera, options);  // throws s2d::Error naming a bad field or model

  std::map<int64_t, Eigen::Isometry3d> refined;
  for (int64_t id = 0; id < 5; ++id) {
    // From the tracker: image (RGB), camera-to-world pose, observed landmarks.
    Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
    world_from_cam.translation() = Eigen::Vector3d(0.1 * id, 0, 0);
    const cv::Mat rgb(120, 160, CV_8UC3, cv::Scalar(90, 140, 200));
    std::vector<Eigen::Vector3d> landmarks;
    for (int i = 0; i < 200; ++i)
      landmarks.emplace_back(0.1 * id - 0.7 + 1.4 * ((i * 37) % 100) / 100.0,
                             -0.5 + 1.0 * ((i * 61) % 100) / 100.0, 2.0);
    // Queued for the worker; the landmarks project with the pose given here.
    mapper.AddKeyframe({id, rgb, world_from_cam, landmarks, {}});
    // What bundle adjustment will make of this pose later.
    refined[id] = world_from_cam;
    refined[id].translation().x() += 0.01;
  }
  // After bundle adjustment or a loop closure: the map is re-fused with the
  // refined poses (keyframes still queued take them too). A loop closure of a
  // monocular VO also rescales keyframes: pass s2d::Keyframe::depth_scale by id.
  mapper.Flush();
  mapper.UpdatePoses(refined, /*depth_scale=*/{});

  // map.ply (+ mesh.ply with tsdf fusion or mapping.mesh) and map_views.png, as one unit: a
  // kill never leaves files of two saves side by side; manifest.txt comes last.
  const s2d::MapFiles files = mapper.Save(out);
  const s2d::PointCloud map = mapper.Map();
  const s2d::DenseMapperStats stats = mapper.Stats();
  double worst = 0;
  for (const auto& p : map.points) worst = std::max(worst, std::abs(p.z() - 2.0));
  std::printf("embed_example: %zu keyframes densified, %zu map points, max |z - 2| = %.4f m, "
              "%zu re-fusion; wrote %s\n", stats.densified, map.size(), worst, stats.pose_updates,
              files.map_ply.c_str());
  return stats.densified == 5 && stats.pose_updates == 1 && map.size() > 1000 && worst < 0.01 ? 0 : 1;
}
