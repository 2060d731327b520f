#include "orb_features.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace s2d::vo {

void Features::InRadius(const Eigen::Vector2d& px, double radius, std::vector<int>* out) const {
  out->clear();
  if (grid_cols == 0) return;
  const int c0 = std::max(0, static_cast<int>(std::floor((px.x() - radius - grid_x0) / cell)));
  const int c1 =
      std::min(grid_cols - 1, static_cast<int>(std::floor((px.x() + radius - grid_x0) / cell)));
  const int r0 = std::max(0, static_cast<int>(std::floor((px.y() - radius - grid_y0) / cell)));
  const int r1 =
      std::min(grid_rows - 1, static_cast<int>(std::floor((px.y() + radius - grid_y0) / cell)));
  const double r2 = radius * radius;
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      for (int i : grid[r * grid_cols + c]) {
        if ((undistorted_px[i] - px).squaredNorm() <= r2) out->push_back(i);
      }
    }
  }
}

namespace {

constexpr int kPatchSize = 31;      // ORB's descriptor patch, pixels
constexpr int kEdgeThreshold = 31;  // corners this close to a level's edge are dropped

}  // namespace

FeatureExtractor::FeatureExtractor(const PinholeCamera& camera, const VoConfig& config)
    : camera_(camera), config_(config) {
  // Over-detect (2 * num_features), then bucket: ORB alone clusters keypoints
  // on the strongest texture.
  const int detect_count = 2 * config.num_features;
  const int levels = config.orb_levels;
  const auto factor = static_cast<float>(config.orb_scale_factor);
  orb_level_ = cv::ORB::create(detect_count, factor, 1, kEdgeThreshold, 0, 2, cv::ORB::FAST_SCORE,
                               kPatchSize, config.orb_fast_threshold);
  if (config.orb_harris_score) {
    orb_harris_ = cv::ORB::create(detect_count, factor, levels, kEdgeThreshold, 0, 2,
                                  cv::ORB::HARRIS_SCORE, kPatchSize, config.orb_fast_threshold);
  }
  // cv::ORB's pyramid scales and per-level quotas (a geometric series), from
  // its float scale factor as it computes them: the same corners, to the bit.
  level_scale_.resize(levels);
  for (int l = 0; l < levels; ++l) {
    level_scale_[l] = static_cast<float>(std::pow(static_cast<double>(factor), l));
  }
  level_quota_.assign(levels, 0);
  const auto shrink = static_cast<float>(1.0 / factor);
  float quota = detect_count * (1 - shrink) /
                (1 - static_cast<float>(std::pow(static_cast<double>(shrink), levels)));
  int assigned = 0;
  for (int l = 0; l + 1 < levels; ++l) {
    level_quota_[l] = cvRound(quota);
    assigned += level_quota_[l];
    quota *= shrink;
  }
  level_quota_[levels - 1] = std::max(detect_count - assigned, 0);
  // Round patch of the centroid angle: half widths per row from the circle
  // below 45 degrees, mirrored (x <-> y) above it so the patch is symmetric.
  const int r = kPatchSize / 2;
  circle_half_width_.assign(r + 1, 0);
  const int diag_hi = cvFloor(r * std::sqrt(2.0) / 2 + 1);
  const int diag_lo = cvCeil(r * std::sqrt(2.0) / 2);
  for (int v = 0; v <= diag_hi; ++v) {
    circle_half_width_[v] = cvRound(std::sqrt(static_cast<double>(r * r - v * v)));
  }
  for (int v = r, col = 0; v >= diag_lo; --v) {
    while (circle_half_width_[col] == circle_half_width_[col + 1]) ++col;
    circle_half_width_[v] = col++;
  }
  pyramid_.resize(levels);
  Eigen::Vector4d b(1e18, 1e18, -1e18, -1e18);
  const int w = camera.width(), h = camera.height();
  for (int i = 0; i <= 8; ++i) {
    const double t = i / 8.0;
    for (const Eigen::Vector2d& p :
         {Eigen::Vector2d(t * (w - 1), 0), Eigen::Vector2d(t * (w - 1), h - 1),
          Eigen::Vector2d(0, t * (h - 1)), Eigen::Vector2d(w - 1, t * (h - 1))}) {
      const Eigen::Vector2d u = camera.UndistortPixel(p);
      if (!u.allFinite()) continue;
      b[0] = std::min(b[0], u.x());
      b[1] = std::min(b[1], u.y());
      b[2] = std::max(b[2], u.x());
      b[3] = std::max(b[3], u.y());
    }
  }
  // Guard against a pathological distortion model.
  b[0] = std::max(b[0], -1.0 * w);
  b[1] = std::max(b[1], -1.0 * h);
  b[2] = std::min(b[2], 2.0 * w);
  b[3] = std::min(b[3], 2.0 * h);
  bounds_ = b;
}

void FeatureExtractor::DetectCorners(int fast_threshold, std::vector<cv::KeyPoint>* out) const {
  out->clear();
  std::vector<cv::KeyPoint> corners;
  // FAST only where corners survive the edge threshold: a corner there needs
  // its neighbours' scores (non-maximum suppression), each its radius-3 circle.
  constexpr int kMargin = kEdgeThreshold - 4;
  for (size_t l = 0; l < pyramid_.size(); ++l) {
    const cv::Mat& level = pyramid_[l];
    corners.clear();
    if (level.cols > 2 * kEdgeThreshold && level.rows > 2 * kEdgeThreshold) {
      const cv::Rect inner(kMargin, kMargin, level.cols - 2 * kMargin, level.rows - 2 * kMargin);
      cv::FAST(level(inner), corners, fast_threshold, /*nonmaxSuppression=*/true);
    }
    for (cv::KeyPoint& k : corners) k.pt += cv::Point2f(kMargin, kMargin);
    cv::KeyPointsFilter::runByImageBorder(corners, level.size(), kEdgeThreshold);
    cv::KeyPointsFilter::retainBest(corners, level_quota_[l]);
    const float s = level_scale_[l];
    for (cv::KeyPoint& k : corners) {
      k.octave = static_cast<int>(l);
      k.size = kPatchSize * s;
      k.pt *= s;
      out->push_back(k);
    }
  }
}

float FeatureExtractor::CentroidAngle(const cv::Mat& level, int x, int y) const {
  const int r = kPatchSize / 2;
  const int step = static_cast<int>(level.step1());
  const uchar* center = level.ptr<uchar>(y) + x;
  int m10 = 0, m01 = 0;
  for (int u = -r; u <= r; ++u) m10 += u * center[u];
  for (int v = 1; v <= r; ++v) {
    // Rows +v and -v together: their sum weighs u, their difference v.
    int v_sum = 0;
    const int w = circle_half_width_[v];
    for (int u = -w; u <= w; ++u) {
      const int below = center[u + v * step], above = center[u - v * step];
      v_sum += below - above;
      m10 += u * (below + above);
    }
    m01 += v * v_sum;
  }
  return cv::fastAtan2(static_cast<float>(m01), static_cast<float>(m10));
}

Features FeatureExtractor::Extract(const cv::Mat& gray) {
  Features f;
  std::vector<cv::KeyPoint> all;
  // cv::ORB's pyramid: each level resized from the one above it.
  pyramid_[0] = gray;
  for (size_t l = 1; l < pyramid_.size(); ++l) {
    const float s = level_scale_[l];
    cv::resize(pyramid_[l - 1], pyramid_[l],
               cv::Size(cvRound(gray.cols / s), cvRound(gray.rows / s)), 0, 0,
               cv::INTER_LINEAR_EXACT);
  }
  if (orb_harris_) {
    orb_harris_->detect(gray, all);  // sets the angles
  } else {
    DetectCorners(config_.orb_fast_threshold, &all);
    if (config_.orb_min_fast_threshold > 0 &&
        config_.orb_min_fast_threshold < config_.orb_fast_threshold &&
        static_cast<int>(all.size()) < config_.num_features) {
      DetectCorners(config_.orb_min_fast_threshold, &all);
    }
  }
  // ORB finds the same corner on several pyramid levels: near-identical
  // descriptors a pixel apart defeat every ratio test, so keep the strongest.
  std::sort(all.begin(), all.end(),
            [](const cv::KeyPoint& a, const cv::KeyPoint& b) { return a.response > b.response; });
  {
    constexpr double kMinSeparationPx = 2.5;
    constexpr int kCell = 4;
    const int gc = gray.cols / kCell + 1, gr = gray.rows / kCell + 1;
    // Kept keypoints per cell as linked lists in flat arrays (no allocation per cell).
    cell_first_.assign(gc * gr, -1);
    std::vector<int> next;
    std::vector<cv::KeyPoint> unique;
    for (const cv::KeyPoint& k : all) {
      const int cx = std::clamp(static_cast<int>(k.pt.x) / kCell, 0, gc - 1);
      const int cy = std::clamp(static_cast<int>(k.pt.y) / kCell, 0, gr - 1);
      bool near = false;
      for (int y = std::max(0, cy - 1); y <= std::min(gr - 1, cy + 1) && !near; ++y) {
        for (int x = std::max(0, cx - 1); x <= std::min(gc - 1, cx + 1) && !near; ++x) {
          for (int i = cell_first_[y * gc + x]; i >= 0; i = next[i]) {
            const double dx = unique[i].pt.x - k.pt.x, dy = unique[i].pt.y - k.pt.y;
            if (dx * dx + dy * dy < kMinSeparationPx * kMinSeparationPx) {
              near = true;
              break;
            }
          }
        }
      }
      if (near) continue;
      next.push_back(cell_first_[cy * gc + cx]);
      cell_first_[cy * gc + cx] = static_cast<int>(unique.size());
      unique.push_back(k);
    }
    all.swap(unique);
  }
  // Spatial bucketing: the strongest keypoints of each cell first, then the
  // strongest of the rest up to num_features.
  const int cols = config_.bucket_cols, rows = config_.bucket_rows;
  const int per_cell = std::max(1, config_.num_features / (cols * rows));
  std::vector<std::vector<int>> cells(cols * rows);
  for (int i = 0; i < static_cast<int>(all.size()); ++i) {
    const int c = std::clamp(static_cast<int>(all[i].pt.x * cols / gray.cols), 0, cols - 1);
    const int r = std::clamp(static_cast<int>(all[i].pt.y * rows / gray.rows), 0, rows - 1);
    cells[r * cols + c].push_back(i);
  }
  std::vector<char> taken(all.size(), 0);
  std::vector<cv::KeyPoint> kept;
  for (auto& cell : cells) {
    std::sort(cell.begin(), cell.end(),
              [&](int a, int b) { return all[a].response > all[b].response; });
    for (int k = 0; k < std::min<int>(per_cell, cell.size()); ++k) {
      taken[cell[k]] = 1;
      kept.push_back(all[cell[k]]);
    }
  }
  if (static_cast<int>(kept.size()) < config_.num_features) {
    std::vector<int> rest;
    for (int i = 0; i < static_cast<int>(all.size()); ++i) {
      if (!taken[i]) rest.push_back(i);
    }
    std::sort(rest.begin(), rest.end(),
              [&](int a, int b) { return all[a].response > all[b].response; });
    for (int i : rest) {
      if (static_cast<int>(kept.size()) >= config_.num_features) break;
      kept.push_back(all[i]);
    }
  }
  if (kept.empty()) return f;
  // Level by level (cv::ORB's order of its output), in level pixels: the
  // descriptors see the same blurred level images as cv::ORB::compute.
  std::stable_sort(kept.begin(), kept.end(), [](const cv::KeyPoint& a, const cv::KeyPoint& b) {
    return a.octave < b.octave;
  });
  f.descriptors.create(static_cast<int>(kept.size()), 32, CV_8U);
  std::vector<cv::KeyPoint> at_level;
  cv::Mat level_descriptors;
  for (size_t begin = 0; begin < kept.size();) {
    const int l = kept[begin].octave;
    size_t end = begin;
    while (end < kept.size() && kept[end].octave == l) ++end;
    const float s = level_scale_[l];
    at_level.clear();
    for (size_t i = begin; i < end; ++i) {
      cv::KeyPoint k = kept[i];
      k.pt = cv::Point2f(static_cast<float>(cvRound(k.pt.x / s)),
                         static_cast<float>(cvRound(k.pt.y / s)));
      if (!orb_harris_)
        kept[i].angle = CentroidAngle(pyramid_[l], cvRound(k.pt.x), cvRound(k.pt.y));
      k.angle = kept[i].angle;
      k.octave = 0;
      at_level.push_back(k);
    }
    orb_level_->compute(pyramid_[l], at_level, level_descriptors);
    // Corners lie inside the edge threshold, so compute drops none of them.
    CV_Assert(level_descriptors.rows == static_cast<int>(end - begin));
    level_descriptors.copyTo(
        f.descriptors.rowRange(static_cast<int>(begin), static_cast<int>(end)));
    begin = end;
  }
  f.keypoints = std::move(kept);
  const size_t n = f.keypoints.size();
  f.normalized.resize(n);
  f.undistorted_px.resize(n);
  f.bearings.resize(n);
  f.weight.resize(n);
  for (size_t i = 0; i < n; ++i) {
    f.weight[i] = std::pow(config_.orb_scale_factor, -std::max(0, f.keypoints[i].octave));
    const Eigen::Vector2d px(f.keypoints[i].pt.x, f.keypoints[i].pt.y);
    Eigen::Vector2d nrm((px.x() - camera_.cx()) / camera_.fx(),
                        (px.y() - camera_.cy()) / camera_.fy());
    if (camera_.HasDistortion()) nrm = camera_.Undistort(nrm);
    f.normalized[i] = nrm;
    f.undistorted_px[i] = Eigen::Vector2d(camera_.fx() * nrm.x() + camera_.cx(),
                                          camera_.fy() * nrm.y() + camera_.cy());
    f.bearings[i] = Eigen::Vector3d(nrm.x(), nrm.y(), 1.0).normalized();
  }
  f.grid_x0 = bounds_[0];
  f.grid_y0 = bounds_[1];
  f.grid_cols = std::max(1, static_cast<int>(std::ceil((bounds_[2] - bounds_[0]) / f.cell)) + 1);
  f.grid_rows = std::max(1, static_cast<int>(std::ceil((bounds_[3] - bounds_[1]) / f.cell)) + 1);
  f.grid.assign(f.grid_cols * f.grid_rows, {});
  for (size_t i = 0; i < n; ++i) {
    const int c = std::clamp(static_cast<int>((f.undistorted_px[i].x() - f.grid_x0) / f.cell), 0,
                             f.grid_cols - 1);
    const int r = std::clamp(static_cast<int>((f.undistorted_px[i].y() - f.grid_y0) / f.cell), 0,
                             f.grid_rows - 1);
    f.grid[r * f.grid_cols + c].push_back(static_cast<int>(i));
  }
  return f;
}

std::vector<std::pair<int, int>> MatchDescriptors(const cv::Mat& d1, const std::vector<int>& idx1,
                                                  const cv::Mat& d2, const std::vector<int>& idx2,
                                                  int max_hamming, double ratio, bool cross_check) {
  std::vector<std::pair<int, int>> out;
  if (d1.empty() || d2.empty()) return out;
  std::vector<int> a = idx1, b = idx2;
  if (a.empty()) {
    a.resize(d1.rows);
    for (int i = 0; i < d1.rows; ++i) a[i] = i;
  }
  if (b.empty()) {
    b.resize(d2.rows);
    for (int i = 0; i < d2.rows; ++i) b[i] = i;
  }
  // Best and second-best in both directions from one distance pass.
  const int kBig = 1 << 20;
  std::vector<int> best_a(a.size(), kBig), second_a(a.size(), kBig), arg_a(a.size(), -1);
  std::vector<int> best_b(b.size(), kBig), arg_b(b.size(), -1);
  for (size_t i = 0; i < a.size(); ++i) {
    const uchar* pa = d1.ptr<uchar>(a[i]);
    for (size_t j = 0; j < b.size(); ++j) {
      const int d = cv::hal::normHamming(pa, d2.ptr<uchar>(b[j]), d1.cols);
      if (d < best_a[i]) {
        second_a[i] = best_a[i];
        best_a[i] = d;
        arg_a[i] = static_cast<int>(j);
      } else if (d < second_a[i]) {
        second_a[i] = d;
      }
      if (d < best_b[j]) {
        best_b[j] = d;
        arg_b[j] = static_cast<int>(i);
      }
    }
  }
  for (size_t i = 0; i < a.size(); ++i) {
    const int j = arg_a[i];
    if (j < 0 || best_a[i] > max_hamming) continue;
    if (ratio < 1.0 && second_a[i] < kBig && best_a[i] >= ratio * second_a[i]) continue;
    if (cross_check && arg_b[j] != static_cast<int>(i)) continue;
    out.emplace_back(a[i], b[j]);
  }
  return out;
}

}  // namespace s2d::vo
