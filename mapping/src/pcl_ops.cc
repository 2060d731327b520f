// The only file that includes PCL: outlier removal and nearest-neighbour queries.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Eigenvalues>

#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "s2d/core/error.h"
#include "s2d/mapping/dense_map.h"

namespace s2d {
namespace {

pcl::PointCloud<pcl::PointXYZ>::Ptr ToPcl(const PointCloud& cloud) {
  auto out = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  out->resize(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    (*out)[i].getVector3fMap() = cloud.points[i];
  }
  return out;
}

// Distance from each point of `query` to its nearest neighbour in `tree`.
std::vector<double> NearestDistances(const PointCloud& query,
                                     const pcl::KdTreeFLANN<pcl::PointXYZ>& tree) {
  std::vector<double> distances(query.size());
  pcl::Indices index(1);
  std::vector<float> sq(1);
  for (size_t i = 0; i < query.size(); ++i) {
    pcl::PointXYZ p;
    p.getVector3fMap() = query.points[i];
    distances[i] = tree.nearestKSearch(p, 1, index, sq) > 0 ? std::sqrt(sq[0])
                                                           : std::numeric_limits<double>::infinity();
  }
  return distances;
}

// Distance from each point of `query` to the surface sampled by `surface`: to
// the plane through its k nearest surface points when the point lies over that
// patch, else to the nearest point. Without the plane, the spacing of the
// samples alone (e.g. 1 cm) would add ~0.4 spacing to every distance.
std::vector<double> SurfaceDistances(const PointCloud& query, const pcl::PointCloud<pcl::PointXYZ>& surface,
                                     const pcl::KdTreeFLANN<pcl::PointXYZ>& tree) {
  constexpr int kNeighbours = 8;
  std::vector<double> distances(query.size(), std::numeric_limits<double>::infinity());
  pcl::Indices index(kNeighbours);
  std::vector<float> sq(kNeighbours);
  for (size_t i = 0; i < query.size(); ++i) {
    pcl::PointXYZ p;
    p.getVector3fMap() = query.points[i];
    const int found = tree.nearestKSearch(p, kNeighbours, index, sq);
    if (found <= 0) continue;
    const double nearest = std::sqrt(sq[0]);
    distances[i] = nearest;
    if (found < 3) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int k = 0; k < found; ++k) mean += surface[index[k]].getVector3fMap().cast<double>();
    mean /= found;
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    double radius = 0;
    for (int k = 0; k < found; ++k) {
      const Eigen::Vector3d d = surface[index[k]].getVector3fMap().cast<double>() - mean;
      cov += d * d.transpose();
      radius = std::max(radius, d.norm());
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    // Only a flat patch (smallest spread well below the others) defines a plane.
    if (eig.eigenvalues()(0) > 0.1 * eig.eigenvalues()(1)) continue;
    const Eigen::Vector3d normal = eig.eigenvectors().col(0);
    const Eigen::Vector3d d = query.points[i].cast<double>() - mean;
    const double along = d.dot(normal);
    const double lateral = (d - along * normal).norm();
    if (lateral <= radius) distances[i] = std::min(nearest, std::abs(along));
  }
  return distances;
}

}  // namespace

PointCloud RemoveStatisticalOutliers(const PointCloud& cloud, int k, double std_ratio) {
  Require(k >= 2, "RemoveStatisticalOutliers: k must be >= 2");
  Require(std_ratio > 0, "RemoveStatisticalOutliers: std_ratio must be > 0");
  if (cloud.size() <= static_cast<size_t>(k)) return cloud;
  pcl::StatisticalOutlierRemoval<pcl::PointXYZ> filter;
  filter.setInputCloud(ToPcl(cloud));
  filter.setMeanK(k);
  filter.setStddevMulThresh(std_ratio);
  pcl::Indices kept;
  filter.filter(kept);
  PointCloud out;
  out.points.reserve(kept.size());
  for (const auto i : kept) {
    out.points.push_back(cloud.points[i]);
    if (cloud.HasColors()) out.colors.push_back(cloud.colors[i]);
    if (cloud.HasNormals()) out.normals.push_back(cloud.normals[i]);
  }
  return out;
}

MapAccuracy EvaluateMap(const PointCloud& map, const PointCloud& gt, double threshold_m) {
  Require(threshold_m > 0, "EvaluateMap: threshold_m must be > 0");
  MapAccuracy acc;
  acc.map_points = map.size();
  acc.gt_points = gt.size();
  acc.threshold_m = threshold_m;
  if (map.empty() || gt.empty()) return acc;

  const auto gt_pcl = ToPcl(gt);
  pcl::KdTreeFLANN<pcl::PointXYZ> gt_tree;
  gt_tree.setInputCloud(gt_pcl);
  // Statistics over at most kMaxQueries evenly strided points per direction keep
  // a room-sized evaluation to seconds.
  constexpr size_t kMaxQueries = 200000;
  const auto strided = [&](const PointCloud& c) {
    if (c.size() <= kMaxQueries) return c;
    PointCloud out;
    const double step = static_cast<double>(c.size()) / kMaxQueries;
    for (size_t k = 0; k < kMaxQueries; ++k) out.points.push_back(c.points[static_cast<size_t>(k * step)]);
    return out;
  };
  std::vector<double> d = SurfaceDistances(strided(map), *gt_pcl, gt_tree);
  double sum = 0;
  for (double x : d) sum += x;
  acc.mean_m = sum / d.size();
  const auto nth = [&](double q) {
    std::vector<double> copy = d;
    const size_t i = std::min(copy.size() - 1, static_cast<size_t>(q * copy.size()));
    std::nth_element(copy.begin(), copy.begin() + i, copy.end());
    return copy[i];
  };
  acc.median_m = nth(0.5);
  acc.p90_m = nth(0.9);
  acc.precision = static_cast<double>(std::count_if(d.begin(), d.end(),
                                                    [&](double x) { return x <= threshold_m; })) /
                  d.size();

  pcl::KdTreeFLANN<pcl::PointXYZ> map_tree;
  map_tree.setInputCloud(ToPcl(map));
  const std::vector<double> back = NearestDistances(strided(gt), map_tree);
  size_t covered = 0;
  for (double x : back) covered += x <= threshold_m;
  acc.completeness = static_cast<double>(covered) / back.size();
  return acc;
}

}  // namespace s2d
