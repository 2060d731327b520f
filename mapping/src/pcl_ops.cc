// The only file that includes PCL: outlier removal and nearest-neighbour queries.
#include <algorithm>
#include <cmath>
#include <vector>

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

  pcl::KdTreeFLANN<pcl::PointXYZ> gt_tree;
  gt_tree.setInputCloud(ToPcl(gt));
  std::vector<double> d = NearestDistances(map, gt_tree);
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

  pcl::KdTreeFLANN<pcl::PointXYZ> map_tree;
  map_tree.setInputCloud(ToPcl(map));
  const std::vector<double> back = NearestDistances(gt, map_tree);
  size_t covered = 0;
  for (double x : back) covered += x <= threshold_m;
  acc.completeness = static_cast<double>(covered) / back.size();
  return acc;
}

}  // namespace s2d
