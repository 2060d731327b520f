// Pictures of a map without a viewer: z-buffered square splats, one
// orthographic top-down view and one perspective view, side by side; below
// them the mesh (tsdf fusion) from the same two views, as flat-shaded triangles.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "s2d/core/error.h"
#include "s2d/mapping/dense_map.h"

namespace s2d {
namespace {

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * v.size()));
  std::nth_element(v.begin(), v.begin() + i, v.end());
  return v[i];
}

// Projection of one view: world point -> (pixel x, pixel y, depth for the
// z-buffer, smaller = nearer), false when not visible.
struct View {
  virtual ~View() = default;
  virtual bool Project(const Eigen::Vector3d& p, double* x, double* y, double* depth,
                       double* radius_px) const = 0;
};

struct OrthoView : View {
  Eigen::Vector3d center, e1, e2, up;
  double scale = 1;  // px per metre
  double cx = 0, cy = 0, spacing_m = 0.02, min_radius = 1;
  bool Project(const Eigen::Vector3d& p, double* x, double* y, double* depth,
               double* radius_px) const override {
    const Eigen::Vector3d d = p - center;
    *x = cx + scale * d.dot(e1);
    *y = cy - scale * d.dot(e2);
    *depth = -d.dot(up);  // highest point wins
    *radius_px = std::max(min_radius, 0.6 * spacing_m * scale);
    return true;
  }
};

struct PerspectiveView : View {
  Eigen::Matrix3d cam_from_world;
  Eigen::Vector3d eye;
  double f = 500, cx = 0, cy = 0, spacing_m = 0.02, min_radius = 1;
  bool Project(const Eigen::Vector3d& p, double* x, double* y, double* depth,
               double* radius_px) const override {
    const Eigen::Vector3d q = cam_from_world * (p - eye);
    if (q.z() <= 0.05) return false;
    *x = cx + f * q.x() / q.z();
    *y = cy + f * q.y() / q.z();
    *depth = q.z();
    *radius_px = std::max(min_radius, 0.6 * spacing_m * f / q.z());
    return true;
  }
};

void Splat(const PointCloud& cloud, const std::vector<bool>& keep, const View& view,
           cv::Mat& image) {
  cv::Mat zbuf(image.size(), CV_64F, cv::Scalar(std::numeric_limits<double>::infinity()));
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (!keep[i]) continue;
    double x, y, z, r;
    if (!view.Project(cloud.points[i].cast<double>(), &x, &y, &z, &r)) continue;
    const int ri = std::min(8, static_cast<int>(std::lround(r)));
    const int xi = static_cast<int>(std::lround(x)), yi = static_cast<int>(std::lround(y));
    if (xi + ri < 0 || yi + ri < 0 || xi - ri >= image.cols || yi - ri >= image.rows) continue;
    const cv::Vec3b c = cloud.HasColors() ? cloud.colors[i] : cv::Vec3b(200, 200, 200);
    for (int v = std::max(0, yi - ri); v <= std::min(image.rows - 1, yi + ri); ++v) {
      double* zrow = zbuf.ptr<double>(v);
      cv::Vec3b* row = image.ptr<cv::Vec3b>(v);
      for (int u = std::max(0, xi - ri); u <= std::min(image.cols - 1, xi + ri); ++u) {
        if (z < zrow[u]) {
          zrow[u] = z;
          row[u] = c;
        }
      }
    }
  }
}

// Flat-shaded, z-buffered triangles in their mean vertex colour; a triangle whose
// centroid lies above `cut` along `up` (the ceiling) is left out, as in Splat.
void Raster(const TriangleMesh& mesh, const Eigen::Vector3d& center, const Eigen::Vector3d& up,
            double cut, const Eigen::Vector3d& light, const View& view, cv::Mat& image) {
  cv::Mat zbuf(image.size(), CV_64F, cv::Scalar(std::numeric_limits<double>::infinity()));
  const bool colored = mesh.colors.size() == mesh.vertices.size();
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices[t[0]].cast<double>(), b = mesh.vertices[t[1]].cast<double>(),
                          c = mesh.vertices[t[2]].cast<double>();
    if (((a + b + c) / 3 - center).dot(up) > cut) continue;
    double x[3], y[3], z[3], r;
    if (!view.Project(a, &x[0], &y[0], &z[0], &r) || !view.Project(b, &x[1], &y[1], &z[1], &r) ||
        !view.Project(c, &x[2], &y[2], &z[2], &r))
      continue;
    const double area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]);
    if (std::abs(area) < 1e-9) continue;
    const int u0 = std::max(0, static_cast<int>(std::floor(std::min({x[0], x[1], x[2]}))));
    const int u1 = std::min(image.cols - 1, static_cast<int>(std::ceil(std::max({x[0], x[1], x[2]}))));
    const int v0 = std::max(0, static_cast<int>(std::floor(std::min({y[0], y[1], y[2]}))));
    const int v1 = std::min(image.rows - 1, static_cast<int>(std::ceil(std::max({y[0], y[1], y[2]}))));
    if (u0 > u1 || v0 > v1) continue;
    Eigen::Vector3d n = (b - a).cross(c - a);
    const double shade = n.norm() > 0 ? 0.3 + 0.7 * std::abs(n.normalized().dot(light)) : 0.3;
    cv::Vec3d color(200, 200, 200);
    if (colored) color = (cv::Vec3d(mesh.colors[t[0]]) + cv::Vec3d(mesh.colors[t[1]]) + cv::Vec3d(mesh.colors[t[2]])) / 3;
    const cv::Vec3b shaded(cv::saturate_cast<uint8_t>(shade * color[0]), cv::saturate_cast<uint8_t>(shade * color[1]),
                           cv::saturate_cast<uint8_t>(shade * color[2]));
    for (int v = v0; v <= v1; ++v) {
      double* zrow = zbuf.ptr<double>(v);
      cv::Vec3b* row = image.ptr<cv::Vec3b>(v);
      for (int u = u0; u <= u1; ++u) {
        // Barycentric weights of the pixel centre (either winding).
        const double w0 = ((x[1] - u) * (y[2] - v) - (x[2] - u) * (y[1] - v)) / area;
        const double w1 = ((x[2] - u) * (y[0] - v) - (x[0] - u) * (y[2] - v)) / area;
        const double w2 = 1 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const double depth = w0 * z[0] + w1 * z[1] + w2 * z[2];
        if (depth < zrow[u]) {
          zrow[u] = depth;
          row[u] = shaded;
        }
      }
    }
  }
}

void DrawTrajectory(const std::vector<Eigen::Vector3d>& trajectory, const View& view,
                    cv::Mat& image) {
  std::vector<cv::Point> pts;
  for (const Eigen::Vector3d& p : trajectory) {
    double x, y, z, r;
    if (view.Project(p, &x, &y, &z, &r)) pts.emplace_back(static_cast<int>(x), static_cast<int>(y));
  }
  if (pts.size() >= 2) cv::polylines(image, pts, false, cv::Scalar(255, 220, 0), 2, cv::LINE_AA);
  if (!pts.empty()) cv::circle(image, pts.front(), 5, cv::Scalar(0, 255, 0), -1, cv::LINE_AA);
}

// A hand-held camera's "up" is tilted by its pitch; the floor is not. Fits a
// plane (RANSAC) to the lowest points along `up` and returns its normal when it
// is a clear, roughly horizontal plane, else `up` unchanged.
Eigen::Vector3d RefineUpWithFloor(const PointCloud& cloud, const Eigen::Vector3d& center,
                                  const Eigen::Vector3d& up) {
  std::vector<double> h;
  const size_t step = std::max<size_t>(1, cloud.size() / 20000);
  for (size_t i = 0; i < cloud.size(); i += step) h.push_back((cloud.points[i].cast<double>() - center).dot(up));
  if (h.size() < 100) return up;
  const double low = Percentile(h, 0.25);
  std::vector<Eigen::Vector3d> candidates;
  for (size_t i = 0; i < cloud.size(); i += step) {
    const Eigen::Vector3d p = cloud.points[i].cast<double>();
    if ((p - center).dot(up) <= low) candidates.push_back(p);
  }
  if (candidates.size() < 50) return up;
  uint64_t state = 88172645463325252ull;  // xorshift: deterministic, no <random> state
  const auto next = [&]() {
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return state % candidates.size();
  };
  const double threshold = 0.03;  // m
  size_t best_inliers = 0;
  Eigen::Vector3d best = up;
  for (int iter = 0; iter < 200; ++iter) {
    const Eigen::Vector3d a = candidates[next()], b = candidates[next()], c = candidates[next()];
    Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() < 1e-9) continue;
    n.normalize();
    if (n.dot(up) < 0) n = -n;
    if (n.dot(up) < std::cos(40.0 * M_PI / 180.0)) continue;
    size_t inliers = 0;
    for (const auto& p : candidates) inliers += std::abs((p - a).dot(n)) < threshold;
    if (inliers > best_inliers) {
      best_inliers = inliers;
      best = n;
    }
  }
  return best_inliers > 0.3 * candidates.size() ? best : up;
}

}  // namespace

cv::Mat RenderMapViews(const PointCloud& cloud, const MapViewOptions& options) {
  return RenderMapViews(cloud, TriangleMesh{}, options);
}

cv::Mat RenderMapViews(const PointCloud& cloud, const TriangleMesh& mesh, const MapViewOptions& options) {
  Require(options.width >= 64 && options.height >= 64, "RenderMapViews: views must be >= 64 px");
  const cv::Scalar background(30, 30, 36);
  cv::Mat top(options.height, options.width, CV_8UC3, background);
  cv::Mat persp(options.height, options.width, CV_8UC3, background);
  // On a dark box of its own: the map may reach the corner, in any colour.
  const auto label = [&background](cv::Mat& img, const std::string& text) {
    int baseline = 0;
    const cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, 0.6, 1, &baseline);
    cv::rectangle(img,
                  cv::Rect(4, 24 - size.height - 6, size.width + 12, size.height + baseline + 10),
                  background, cv::FILLED);
    cv::putText(img, text, cv::Point(10, 24), cv::FONT_HERSHEY_SIMPLEX, 0.6,
                cv::Scalar(240, 240, 240), 1, cv::LINE_AA);
  };
  cv::Mat mesh_top, mesh_persp;
  if (!mesh.empty()) {
    mesh_top = top.clone();
    mesh_persp = top.clone();
  }
  // The views of the points, with the mesh's below them when there is one.
  const auto compose = [&]() {
    cv::Mat out;
    cv::hconcat(top, persp, out);
    if (mesh.empty()) return out;
    cv::Mat below, both;
    cv::hconcat(mesh_top, mesh_persp, below);
    cv::vconcat(out, below, both);
    return both;
  };
  if (cloud.empty()) {
    label(top, "empty map");
    label(persp, "empty map");
    if (!mesh.empty()) {
      label(mesh_top, "mesh without points");
      label(mesh_persp, "mesh without points");
    }
    return compose();
  }

  // Frame of the pictures: centroid, up, principal horizontal axis.
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  for (const auto& p : cloud.points) center += p.cast<double>();
  center /= cloud.size();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  const size_t step = std::max<size_t>(1, cloud.size() / 200000);
  size_t n = 0;
  for (size_t i = 0; i < cloud.size(); i += step, ++n) {
    const Eigen::Vector3d d = cloud.points[i].cast<double>() - center;
    cov += d * d.transpose();
  }
  cov /= std::max<size_t>(1, n);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Vector3d up = options.up.norm() > 0 ? options.up.normalized() : eig.eigenvectors().col(0);
  up = RefineUpWithFloor(cloud, center, up);
  Eigen::Vector3d e1 = eig.eigenvectors().col(2);
  e1 = (e1 - e1.dot(up) * up);
  if (e1.norm() < 1e-6) e1 = up.unitOrthogonal();
  e1.normalize();
  const Eigen::Vector3d e2 = up.cross(e1);

  // Robust extents in that frame, and a ceiling cut: a dense layer of points at
  // the very top (a room's ceiling) would hide everything from above.
  std::vector<double> a1, a2, h;
  a1.reserve(cloud.size() / step + 1);
  for (size_t i = 0; i < cloud.size(); i += step) {
    const Eigen::Vector3d d = cloud.points[i].cast<double>() - center;
    a1.push_back(d.dot(e1));
    a2.push_back(d.dot(e2));
    h.push_back(d.dot(up));
  }
  double x_lo = Percentile(a1, 0.01), x_hi = Percentile(a1, 0.99);
  double y_lo = Percentile(a2, 0.01), y_hi = Percentile(a2, 0.99);
  // The cameras usually stand outside the part of the room they mapped.
  for (const Eigen::Vector3d& p : options.trajectory) {
    x_lo = std::min(x_lo, (p - center).dot(e1) - 0.1);
    x_hi = std::max(x_hi, (p - center).dot(e1) + 0.1);
    y_lo = std::min(y_lo, (p - center).dot(e2) - 0.1);
    y_hi = std::max(y_hi, (p - center).dot(e2) + 0.1);
  }
  const double h_lo = Percentile(h, 0.01), h_hi = Percentile(h, 0.99);
  const double h_range = std::max(1e-6, h_hi - h_lo);
  size_t near_top = 0;
  for (double v : h) near_top += v > h_hi - 0.08 * h_range;
  const bool has_ceiling = near_top > 0.10 * h.size();
  const double cut = has_ceiling ? h_hi - 0.12 * h_range : std::numeric_limits<double>::infinity();
  std::vector<bool> keep(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    keep[i] = (cloud.points[i].cast<double>() - center).dot(up) <= cut;
  }
  // Point spacing from the surface area of the robust box (surfaces, not volume).
  const double ex = std::max(0.05, x_hi - x_lo), ey = std::max(0.05, y_hi - y_lo),
               ez = std::max(0.05, h_range);
  const double area = 2 * (ex * ey + ey * ez + ez * ex);
  const double spacing = std::sqrt(area / cloud.size());

  OrthoView ortho;
  ortho.center = center + e1 * 0.5 * (x_lo + x_hi) + e2 * 0.5 * (y_lo + y_hi);
  ortho.e1 = e1;
  ortho.e2 = e2;
  ortho.up = up;
  ortho.scale = 0.9 * std::min(options.width / ex, options.height / ey);
  ortho.cx = options.width / 2.0;
  ortho.cy = options.height / 2.0;
  ortho.spacing_m = spacing;
  ortho.min_radius = options.point_radius_px;
  Splat(cloud, keep, ortho, top);
  DrawTrajectory(options.trajectory, ortho, top);

  PerspectiveView view;
  const double elevation = 50.0 * M_PI / 180.0;
  const double half_fov = 30.0 * M_PI / 180.0;
  const double radius = 0.5 * std::sqrt(ex * ex + ey * ey + ez * ez);
  const Eigen::Vector3d target = ortho.center + up * (0.5 * (h_lo + h_hi));
  view.eye = target + (radius / std::tan(half_fov)) *
                          (-e2 * std::cos(elevation) + up * std::sin(elevation));
  const Eigen::Vector3d z = (target - view.eye).normalized();
  const Eigen::Vector3d y = -(up - up.dot(z) * z).normalized();
  const Eigen::Vector3d x = y.cross(z);
  view.cam_from_world.row(0) = x.transpose();
  view.cam_from_world.row(1) = y.transpose();
  view.cam_from_world.row(2) = z.transpose();
  view.f = 0.5 * std::min(options.width, options.height) / std::tan(half_fov);
  view.cx = options.width / 2.0;
  view.cy = options.height / 2.0;
  view.spacing_m = spacing;
  view.min_radius = options.point_radius_px;
  Splat(cloud, keep, view, persp);
  DrawTrajectory(options.trajectory, view, persp);

  char text[160];
  std::snprintf(text, sizeof(text), "top-down, %.1f x %.1f m%s", ex, ey,
                has_ceiling ? " (ceiling cut)" : "");
  label(top, text);
  std::snprintf(text, sizeof(text), "perspective, %zu points", cloud.size());
  label(persp, text);
  if (!mesh.empty()) {
    // Light from above and to one side: floors bright, walls in two shades.
    const Eigen::Vector3d light = (up + 0.6 * e1 + 0.3 * e2).normalized();
    Raster(mesh, center, up, cut, light, ortho, mesh_top);
    DrawTrajectory(options.trajectory, ortho, mesh_top);
    Raster(mesh, center, up, cut, light, view, mesh_persp);
    DrawTrajectory(options.trajectory, view, mesh_persp);
    std::snprintf(text, sizeof(text), "mesh, top-down%s", has_ceiling ? " (ceiling cut)" : "");
    label(mesh_top, text);
    std::snprintf(text, sizeof(text), "mesh, perspective, %zu triangles", mesh.triangles.size());
    label(mesh_persp, text);
  }
  return compose();
}

}  // namespace s2d
