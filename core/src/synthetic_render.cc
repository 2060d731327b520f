// Ray casting, procedural textures and shading of the synthetic scenes.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>
#include <vector>

#include "s2d/core/error.h"
#include "synthetic_internal.h"

namespace s2d {
namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace
namespace synth {
namespace {

// Integer hash (murmur3 finaliser on a mix of the lattice coordinates).
inline uint32_t Hash(int32_t x, int32_t y, uint32_t seed) {
  uint32_t h = seed * 0x9E3779B1u ^ static_cast<uint32_t>(x) * 0x85EBCA77u ^
               static_cast<uint32_t>(y) * 0xC2B2AE3Du;
  h ^= h >> 16;
  h *= 0x7FEB352Du;
  h ^= h >> 15;
  h *= 0x846CA68Bu;
  h ^= h >> 16;
  return h;
}
inline double Hash01(int32_t x, int32_t y, uint32_t seed) {
  return Hash(x, y, seed) * (1.0 / 4294967296.0);
}

inline double Smooth(double t) { return t * t * (3 - 2 * t); }
inline double Lerp(double a, double b, double t) { return a + (b - a) * t; }
inline Vec3 Mix(const Vec3& a, const Vec3& b, double t) { return a + (b - a) * t; }
inline double SmoothStep(double e0, double e1, double x) {
  return Smooth(std::clamp((x - e0) / (e1 - e0), 0.0, 1.0));
}

// Gradient (Perlin) noise mapped to about [0, 1]; value noise looked blocky.
double Noise(double x, double y, uint32_t seed) {
  static const double kGx[8] = {1, -1, 0, 0, 0.70710678, -0.70710678, 0.70710678, -0.70710678};
  static const double kGy[8] = {0, 0, 1, -1, 0.70710678, 0.70710678, -0.70710678, -0.70710678};
  const double fx = std::floor(x), fy = std::floor(y);
  const int32_t ix = static_cast<int32_t>(fx), iy = static_cast<int32_t>(fy);
  const double tx = x - fx, ty = y - fy;
  auto grad = [&](int32_t i, int32_t j, double dx, double dy) {
    const uint32_t h = Hash(i, j, seed) & 7u;
    return kGx[h] * dx + kGy[h] * dy;
  };
  auto fade = [](double t) { return t * t * t * (t * (6 * t - 15) + 10); };
  const double u = fade(tx), v = fade(ty);
  const double n =
      Lerp(Lerp(grad(ix, iy, tx, ty), grad(ix + 1, iy, tx - 1, ty), u),
           Lerp(grad(ix, iy + 1, tx, ty - 1), grad(ix + 1, iy + 1, tx - 1, ty - 1), u), v);
  return std::clamp(0.5 + 0.75 * n, 0.0, 1.0);
}

// Fractal (fBm) value noise in [0, 1].
double Fbm(double x, double y, uint32_t seed, int octaves) {
  double sum = 0, amplitude = 1, norm = 0;
  for (int i = 0; i < octaves; ++i) {
    sum += amplitude * Noise(x, y, seed + 101u * i);
    norm += amplitude;
    amplitude *= 0.5;
    // Rotate a little between octaves to hide the lattice.
    const double nx = 1.6 * x + 1.2 * y + 17.3, ny = -1.2 * x + 1.6 * y + 5.1;
    x = nx;
    y = ny;
  }
  return sum / norm;
}

inline double Frac(double x) { return x - std::floor(x); }

}  // namespace

Vec3 Albedo(const Material& m, const Vec2& uv_m) {
  const double ca = std::cos(m.angle), sa = std::sin(m.angle);
  const double s = 1.0 / m.scale_m;
  const double u = (ca * uv_m.x() - sa * uv_m.y()) * s;
  const double v = (sa * uv_m.x() + ca * uv_m.y()) * s;
  const uint32_t seed = m.seed;
  Vec3 c = m.c1;
  switch (m.texture) {
    case Texture::kPaint:
      break;
    case Texture::kPlaster: {
      const double n = Fbm(u, v, seed, 4);
      c = Mix(m.c1, m.c2, SmoothStep(0.3, 0.7, n));
      c *= 0.78 + 0.44 * Fbm(u * 5, v * 5, seed + 7, 2);
      // Sparse small stains: corners for feature detectors on plain walls.
      const double speck = Noise(u * 14, v * 14, seed + 8);
      if (speck > 0.72) c *= 1 - 0.35 * SmoothStep(0.72, 0.8, speck);
      break;
    }
    case Texture::kWood: {
      // Planks along u, 1 unit wide in v, staggered ends every ~6 units.
      const double row = std::floor(v);
      const double plank_shift = 6 * Hash01(static_cast<int32_t>(row), 3, seed);
      const double col = std::floor((u + plank_shift) / 6);
      const uint32_t plank = Hash(static_cast<int32_t>(row), static_cast<int32_t>(col), seed);
      const double fv = v - row, fu = Frac((u + plank_shift) / 6) * 6;
      const double g = fv * 7 + 1.5 * Fbm(u * 0.4, fv * 2 + row * 3.7, seed + plank % 97, 3) +
                       (plank % 13) * 0.37;
      const double ring = std::pow(0.5 + 0.5 * std::sin(g * 2 * kPi), 3.0);
      c = Mix(m.c1, m.c2, ring);
      c *= 0.8 + 0.4 * ((plank >> 8) % 256) / 255.0;
      c *= 0.9 + 0.2 * Noise(u * 3, v * 30, seed + 5);
      if (fv < 0.04 || fv > 0.96 || fu < 0.03) c = Mix(c, m.c3, 0.8);  // seams
      break;
    }
    case Texture::kTiles:
    case Texture::kChecker: {
      const double iu = std::floor(u), iv = std::floor(v);
      const double fu = u - iu, fv = v - iv;
      const int32_t a = static_cast<int32_t>(iu), b = static_cast<int32_t>(iv);
      const bool odd = ((a + b) & 1) != 0;
      c = odd ? m.c1 : m.c2;
      c *= 0.85 + 0.3 * Hash01(a, b, seed);
      c *= 0.9 + 0.2 * Fbm(u * 3, v * 3, seed + 3, 2);
      if (m.texture == Texture::kTiles) {
        const double grout = 0.05;
        if (fu < grout || fv < grout) c = m.c3;
      }
      break;
    }
    case Texture::kStripes: {
      // Stripes of random width (0.3..1 unit) built by hashing unit cells.
      const double wobble = 0.15 * Fbm(v * 0.3, u * 0.1, seed + 11, 2);
      const double x = u + wobble;
      const int32_t cell = static_cast<int32_t>(std::floor(x));
      const double f = x - std::floor(x);
      const double split = 0.3 + 0.4 * Hash01(cell, 1, seed);
      const uint32_t pick = Hash(cell, f < split ? 2 : 3, seed) % 3;
      c = pick == 0 ? m.c1 : pick == 1 ? m.c2 : m.c3;
      if (std::abs(f - split) < 0.04 || f < 0.04) c *= 0.6;  // thin dark lines
      c *= 0.9 + 0.2 * Noise(u * 8, v * 8, seed + 9);
      break;
    }
    case Texture::kBlotches: {
      const double n = Fbm(u, v, seed, 4);
      c = Mix(m.c1, m.c2, SmoothStep(0.5, 0.56, n));
      const double spots = Noise(u * 4, v * 4, seed + 13);
      if (spots > 0.78) c = Mix(c, m.c3, SmoothStep(0.78, 0.82, spots));
      c *= 0.9 + 0.2 * Noise(u * 10, v * 10, seed + 17);
      break;
    }
    case Texture::kBricks: {
      const double row = std::floor(v);
      const double x = u / 2 + (static_cast<int64_t>(row) % 2 != 0 ? 0.5 : 0.0);
      const double col = std::floor(x);
      const double fu = (x - col) * 2, fv = v - row;
      const int32_t a = static_cast<int32_t>(col), b = static_cast<int32_t>(row);
      c = Mix(m.c1, m.c2, Hash01(a, b, seed));
      c *= 0.85 + 0.3 * Fbm(u * 4, v * 4, seed + 21, 2);
      if (fu < 0.06 || fv < 0.08) c = m.c3;
      break;
    }
    case Texture::kMosaic: {
      // Voronoi cells with jittered sites; the cell's colour is the palette
      // colour or a hashed variation of it.
      const double iu = std::floor(u), iv = std::floor(v);
      double best = 1e9, second = 1e9;
      uint32_t best_id = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int32_t cx = static_cast<int32_t>(iu) + dx, cy = static_cast<int32_t>(iv) + dy;
          const double px = cx + Hash01(cx, cy, seed), py = cy + Hash01(cx, cy, seed + 1);
          const double d2 = (px - u) * (px - u) + (py - v) * (py - v);
          if (d2 < best) {
            second = best;
            best = d2;
            best_id = Hash(cx, cy, seed + 2);
          } else if (d2 < second) {
            second = d2;
          }
        }
      }
      const Vec3 palette[4] = {m.c1, m.c2, m.c3, Vec3(0.85, 0.82, 0.75)};
      c = palette[best_id % 4];
      c = c.cwiseProduct(Vec3(0.7 + 0.6 * ((best_id >> 4) % 64) / 63.0,
                              0.7 + 0.6 * ((best_id >> 10) % 64) / 63.0,
                              0.7 + 0.6 * ((best_id >> 16) % 64) / 63.0));
      if (std::sqrt(second) - std::sqrt(best) < 0.05) c *= 0.25;  // cell borders
      break;
    }
    case Texture::kCarpet: {
      const double coarse = Fbm(u * 0.5, v * 0.5, seed, 3);
      c = Mix(m.c1, m.c2, SmoothStep(0.35, 0.65, coarse));
      c *= 0.75 + 0.5 * Noise(u * 12, v * 12, seed + 23);
      break;
    }
  }
  return c.cwiseMax(0.0).cwiseMin(1.0);
}

void FinishPrimitive(Primitive* p) {
  p->local_from_world = p->world_from_local.inverse();
  p->bound_center = p->world_from_local.translation();
  switch (p->shape) {
    case Shape::kBox:
      p->bound_radius = p->half.norm();
      break;
    case Shape::kCylinder:
      p->bound_radius = std::hypot(p->half.x(), p->half.z());
      break;
    case Shape::kSphere:
      p->bound_radius = p->half.x();
      break;
  }
}

double DistanceToPrimitive(const Primitive& p, const Vec3& point_in_world) {
  const Vec3 q = p.local_from_world * point_in_world;
  switch (p.shape) {
    case Shape::kBox:
      return (q.cwiseAbs() - p.half).cwiseMax(0.0).norm();
    case Shape::kCylinder: {
      const double radial = std::max(std::hypot(q.x(), q.y()) - p.half.x(), 0.0);
      const double axial = std::max(std::abs(q.z()) - p.half.z(), 0.0);
      return std::hypot(radial, axial);
    }
    case Shape::kSphere:
      return std::max(q.norm() - p.half.x(), 0.0);
  }
  return 0;
}

namespace {

// Ray (local frame) against a primitive; hit t in (t_min, t_max).
bool IntersectLocal(const Primitive& p, const Vec3& o, const Vec3& d, double t_min, double t_max,
                    double* t_out, Vec3* normal_local, Vec2* uv, bool* top) {
  *top = false;
  switch (p.shape) {
    case Shape::kBox: {
      double t_near = -1e300, t_far = 1e300;
      int axis = -1;
      for (int i = 0; i < 3; ++i) {
        if (std::abs(d[i]) < 1e-15) {
          if (std::abs(o[i]) > p.half[i]) return false;
          continue;
        }
        const double inv = 1.0 / d[i];
        double t1 = (-p.half[i] - o[i]) * inv, t2 = (p.half[i] - o[i]) * inv;
        if (t1 > t2) std::swap(t1, t2);
        if (t1 > t_near) {
          t_near = t1;
          axis = i;
        }
        t_far = std::min(t_far, t2);
        if (t_near > t_far) return false;
      }
      if (axis < 0 || t_near <= t_min || t_near >= t_max) return false;
      *t_out = t_near;
      *normal_local = Vec3::Zero();
      (*normal_local)[axis] = d[axis] > 0 ? -1 : 1;
      const Vec3 q = o + t_near * d;
      if (axis == 0) *uv = Vec2(q.y(), q.z());
      if (axis == 1) *uv = Vec2(q.x(), q.z());
      if (axis == 2) {
        *uv = Vec2(q.x(), q.y());
        *top = (*normal_local)[2] > 0;
      }
      return true;
    }
    case Shape::kCylinder: {
      const double r = p.half.x(), h = p.half.z();
      double best = t_max;
      bool found = false;
      const double a = d.x() * d.x() + d.y() * d.y();
      if (a > 1e-18) {
        const double b = o.x() * d.x() + o.y() * d.y();
        const double c = o.x() * o.x() + o.y() * o.y() - r * r;
        const double disc = b * b - a * c;
        if (disc >= 0) {
          const double t = (-b - std::sqrt(disc)) / a;
          if (t > t_min && t < best && std::abs(o.z() + t * d.z()) <= h) {
            best = t;
            found = true;
            const Vec3 q = o + t * d;
            *normal_local = Vec3(q.x() / r, q.y() / r, 0);
            *uv = Vec2(r * std::atan2(q.y(), q.x()), q.z());
            *top = false;
          }
        }
      }
      if (std::abs(d.z()) > 1e-15) {
        for (const double zc : {-h, h}) {
          const double t = (zc - o.z()) / d.z();
          if (!(t > t_min && t < best)) continue;
          const double x = o.x() + t * d.x(), y = o.y() + t * d.y();
          if (x * x + y * y > r * r) continue;
          // Only the cap facing the ray is hit first from outside.
          if ((zc > 0) != (d.z() < 0)) continue;
          best = t;
          found = true;
          *normal_local = Vec3(0, 0, zc > 0 ? 1 : -1);
          *uv = Vec2(x, y);
          *top = true;
        }
      }
      if (found) *t_out = best;
      return found;
    }
    case Shape::kSphere: {
      const double r = p.half.x();
      const double a = d.squaredNorm(), b = o.dot(d), c = o.squaredNorm() - r * r;
      const double disc = b * b - a * c;
      if (disc < 0) return false;
      const double t = (-b - std::sqrt(disc)) / a;
      if (!(t > t_min && t < t_max)) return false;
      const Vec3 q = o + t * d;
      *t_out = t;
      *normal_local = q / r;
      *uv = Vec2(r * std::atan2(q.y(), q.x()), r * std::asin(std::clamp(q.z() / r, -1.0, 1.0)));
      return true;
    }
  }
  return false;
}

// Conservative bounding-sphere test for the segment (t_min, t_max).
inline bool MayHit(const Primitive& p, const Vec3& o, const Vec3& d, double t_min, double t_max) {
  const Vec3 oc = p.bound_center - o;
  const double dd = d.squaredNorm();
  const double b = oc.dot(d);
  const double c = oc.squaredNorm() - p.bound_radius * p.bound_radius;
  const double disc = b * b - dd * c;
  if (disc < 0) return false;
  const double s = std::sqrt(disc);
  return (b + s) / dd > t_min && (b - s) / dd < t_max;
}

}  // namespace
}  // namespace synth

using synth::Hit;
using synth::Primitive;
using synth::Vec2;
using synth::Vec3;

bool SyntheticScene::Impl::Intersect(const Vec3& o, const Vec3& d, double t_min, double t_max,
                                     const std::vector<int>* candidates, Hit* hit) const {
  bool found = false;
  // Room: the ray leaves the box [0, room] through the face with the smallest exit t.
  {
    double t_exit = 1e300;
    int face = -1;
    for (int i = 0; i < 3; ++i) {
      if (d[i] > 1e-15) {
        const double t = (room[i] - o[i]) / d[i];
        if (t < t_exit) t_exit = t, face = 2 * i + 1;
      } else if (d[i] < -1e-15) {
        const double t = -o[i] / d[i];
        if (t < t_exit) t_exit = t, face = 2 * i;
      }
    }
    if (face >= 0 && t_exit > t_min && t_exit < t_max) {
      found = true;
      t_max = t_exit;
      hit->t = t_exit;
      const Vec3 q = o + t_exit * d;
      const int axis = face / 2;
      hit->normal = Vec3::Zero();
      hit->normal[axis] = (face % 2 == 1) ? -1 : 1;
      if (axis == 2) {
        hit->uv = Vec2(q.x(), q.y());
        hit->material = face == 5 ? ceiling_material : floor_material;
      } else {
        hit->uv = Vec2(axis == 0 ? q.y() : q.x(), q.z());
        hit->material = wall_materials[face];
      }
    }
  }
  auto test = [&](const Primitive& p) {
    if (!synth::MayHit(p, o, d, t_min, t_max)) return;
    const Vec3 ol = p.local_from_world * o;
    const Vec3 dl = p.local_from_world.linear() * d;
    double t;
    Vec3 n;
    Vec2 uv;
    bool top;
    if (!synth::IntersectLocal(p, ol, dl, t_min, t_max, &t, &n, &uv, &top)) return;
    found = true;
    t_max = t;
    hit->t = t;
    hit->normal = p.world_from_local.linear() * n;
    hit->uv = uv;
    hit->material = top ? p.top_material : p.material;
  };
  if (candidates) {
    for (const int i : *candidates) test(primitives[i]);
  } else {
    for (const Primitive& p : primitives) test(p);
  }
  return found;
}

namespace {
// Cube-map cell of a direction: face (major axis and sign) and a
// kLightCells x kLightCells grid on it.
int CubeCell(const Vec3& d, int n) {
  const Vec3 a = d.cwiseAbs();
  int axis = 0;
  if (a.y() > a[axis]) axis = 1;
  if (a.z() > a[axis]) axis = 2;
  const int face = 2 * axis + (d[axis] < 0 ? 1 : 0);
  const double u = d[(axis + 1) % 3] / a[axis], v = d[(axis + 2) % 3] / a[axis];
  const int iu = std::clamp(static_cast<int>((u + 1) * 0.5 * n), 0, n - 1);
  const int iv = std::clamp(static_cast<int>((v + 1) * 0.5 * n), 0, n - 1);
  return (face * n + iv) * n + iu;
}
// Unit direction through (u, v) in [-1, 1]^2 on a cube face.
Vec3 CubeDirection(int face, double u, double v) {
  const int axis = face / 2;
  Vec3 d;
  d[axis] = face % 2 ? -1 : 1;
  d[(axis + 1) % 3] = u;
  d[(axis + 2) % 3] = v;
  return d.normalized();
}
}  // namespace

void SyntheticScene::Impl::BuildLightBuffers() {
  const int n = kLightCells;
  // Centre direction and angular radius of every cell.
  std::vector<Vec3> centers(6 * n * n);
  std::vector<double> radii(6 * n * n);
  for (int face = 0; face < 6; ++face) {
    for (int iv = 0; iv < n; ++iv) {
      for (int iu = 0; iu < n; ++iu) {
        const int cell = (face * n + iv) * n + iu;
        const double u0 = -1 + 2.0 * iu / n, v0 = -1 + 2.0 * iv / n, step = 2.0 / n;
        centers[cell] = CubeDirection(face, u0 + step / 2, v0 + step / 2);
        double r = 0;
        for (int k = 0; k < 4; ++k) {
          const Vec3 corner = CubeDirection(face, u0 + (k & 1) * step, v0 + (k / 2) * step);
          r = std::max(r, std::acos(std::clamp(corner.dot(centers[cell]), -1.0, 1.0)));
        }
        radii[cell] = r;
      }
    }
  }
  light_buffers.assign(lights.size(), std::vector<std::vector<int>>(6 * n * n));
  for (size_t l = 0; l < lights.size(); ++l) {
    for (size_t i = 0; i < primitives.size(); ++i) {
      if (!primitives[i].casts_shadow) continue;
      const Vec3 to = primitives[i].bound_center - lights[l].position_in_world;
      const double dist = to.norm(), r = primitives[i].bound_radius * 1.001 + 1e-6;
      const bool all = dist <= r;
      const double half_angle = all ? kPi : std::asin(r / dist);
      const Vec3 dir = all ? Vec3::UnitZ() : Vec3(to / dist);
      for (int cell = 0; cell < 6 * n * n; ++cell) {
        const double angle = std::acos(std::clamp(centers[cell].dot(dir), -1.0, 1.0));
        if (all || angle <= half_angle + radii[cell]) {
          light_buffers[l][cell].push_back(static_cast<int>(i));
        }
      }
    }
  }
}

bool SyntheticScene::Impl::Occluded(const Vec3& point, int light) const {
  const Vec3& light_position = lights[light].position_in_world;
  const Vec3 d = light_position - point;
  for (const int i : light_buffers[light][CubeCell(-d, kLightCells)]) {
    const Primitive& p = primitives[i];
    if (!synth::MayHit(p, point, d, 0, 1)) continue;
    const Vec3 ol = p.local_from_world * point;
    const Vec3 dl = p.local_from_world.linear() * d;
    double t;
    Vec3 n;
    Vec2 uv;
    bool top;
    if (synth::IntersectLocal(p, ol, dl, 1e-9, 1 - 1e-6, &t, &n, &uv, &top)) return true;
  }
  return false;
}

Vec3 SyntheticScene::Impl::Shade(const Vec3& point, const Hit& hit) const {
  const Vec3 albedo = synth::Albedo(materials[hit.material], hit.uv);
  // Hemispherical ambient: faces looking up get a little more (light bounced off
  // the ceiling and walls is not simulated).
  double irradiance = ambient * (0.8 + 0.2 * hit.normal.z());
  const Vec3 start = point + 1e-5 * hit.normal;
  for (size_t l = 0; l < lights.size(); ++l) {
    const synth::Light& light = lights[l];
    const Vec3 to_light = light.position_in_world - point;
    const double d2 = to_light.squaredNorm();
    const double cos_theta = hit.normal.dot(to_light) / std::sqrt(d2);
    if (cos_theta <= 0) continue;
    if (config.shadows && Occluded(start, static_cast<int>(l))) continue;
    irradiance += light.power * cos_theta / (d2 + 1.0);
  }
  return albedo * irradiance;
}

RgbdFrame SyntheticScene::Render(const PinholeCamera& camera,
                                 const Eigen::Isometry3d& world_from_cam, int num_threads) const {
  Require(camera.IsValid(), "SyntheticScene::Render: invalid camera");
  const Impl& s = *impl_;
  if (num_threads <= 0) num_threads = s.config.num_threads;
  const int width = camera.width(), height = camera.height();
  RgbdFrame frame;
  frame.camera = camera;
  frame.world_from_cam = world_from_cam;
  frame.rgb = cv::Mat(height, width, CV_8UC3);
  frame.depth = cv::Mat(height, width, CV_32F);
  const Eigen::Matrix3d world_from_cam_rot = world_from_cam.linear();
  const Vec3 origin = world_from_cam.translation();
  const bool distorted = camera.HasDistortion();
  // Primitives whose bounding sphere touches a tile's frustum: primary rays test
  // only those (the room is always tested).
  constexpr int kTile = 16;
  const int tiles_x = (width + kTile - 1) / kTile, tiles_y = (height + kTile - 1) / kTile;
  std::vector<Vec3> centers_in_cam(s.primitives.size());
  const Eigen::Isometry3d cam_from_world = world_from_cam.inverse();
  for (size_t i = 0; i < s.primitives.size(); ++i)
    centers_in_cam[i] = cam_from_world * s.primitives[i].bound_center;

  // Gamma lookup for linear -> sRGB-ish 8-bit.
  std::vector<uint8_t> gamma(4096);
  for (int i = 0; i < 4096; ++i)
    gamma[i] = static_cast<uint8_t>(std::lround(255 * std::pow(i / 4095.0, 1 / 2.2)));

  std::atomic<int> next_tile{0};
  auto worker = [&]() {
    std::vector<int> candidates;
    for (int tile = next_tile++; tile < tiles_x * tiles_y; tile = next_tile++) {
      const int x0 = (tile % tiles_x) * kTile, y0 = (tile / tiles_x) * kTile;
      const int x1 = std::min(x0 + kTile, width), y1 = std::min(y0 + kTile, height);
      candidates.clear();
      if (distorted) {
        for (size_t i = 0; i < s.primitives.size(); ++i) candidates.push_back(static_cast<int>(i));
      } else {
        const double u0 = (x0 - 0.5 - camera.cx()) / camera.fx();
        const double u1 = (x1 - 0.5 - camera.cx()) / camera.fx();
        const double v0 = (y0 - 0.5 - camera.cy()) / camera.fy();
        const double v1 = (y1 - 0.5 - camera.cy()) / camera.fy();
        const Vec3 corners[4] = {{u0, v0, 1}, {u1, v0, 1}, {u1, v1, 1}, {u0, v1, 1}};
        Vec3 normals[4];
        for (int k = 0; k < 4; ++k) {
          normals[k] = corners[k].cross(corners[(k + 1) % 4]).normalized();
          if (normals[k].dot(Vec3(0.5 * (u0 + u1), 0.5 * (v0 + v1), 1)) < 0) normals[k] *= -1;
        }
        for (size_t i = 0; i < s.primitives.size(); ++i) {
          const double r = s.primitives[i].bound_radius;
          bool inside = true;
          for (int k = 0; k < 4 && inside; ++k) inside = normals[k].dot(centers_in_cam[i]) >= -r;
          if (inside) candidates.push_back(static_cast<int>(i));
        }
      }
      for (int y = y0; y < y1; ++y) {
        uint8_t* rgb = frame.rgb.ptr<uint8_t>(y);
        float* depth = frame.depth.ptr<float>(y);
        for (int x = x0; x < x1; ++x) {
          // Camera ray with z = 1, so the hit parameter is the z-depth.
          const Vec3 d_cam = distorted ? camera.Unproject(Eigen::Vector2d(x, y), 1.0)
                                       : Vec3((x - camera.cx()) / camera.fx(),
                                              (y - camera.cy()) / camera.fy(), 1.0);
          const Vec3 d = world_from_cam_rot * d_cam;
          Hit hit;
          if (!s.Intersect(origin, d, 1e-9, 1e300, &candidates, &hit)) {
            depth[x] = 0;
            rgb[3 * x] = rgb[3 * x + 1] = rgb[3 * x + 2] = 0;
            continue;
          }
          depth[x] = static_cast<float>(hit.t);
          const Vec3 color = s.Shade(origin + hit.t * d, hit);
          for (int ch = 0; ch < 3; ++ch) {
            const int idx = static_cast<int>(std::clamp(color[ch], 0.0, 1.0) * 4095 + 0.5);
            rgb[3 * x + ch] = gamma[idx];
          }
        }
      }
    }
  };
  num_threads = std::max(1, std::min(num_threads, tiles_x * tiles_y));
  if (num_threads == 1) {
    worker();
  } else {
    std::vector<std::thread> threads;
    for (int i = 0; i < num_threads; ++i) threads.emplace_back(worker);
    for (auto& t : threads) t.join();
  }
  return frame;
}

std::optional<double> SyntheticScene::CastRay(const Eigen::Vector3d& origin_in_world,
                                              const Eigen::Vector3d& direction_in_world) const {
  Hit hit;
  const Vec3 d = direction_in_world.normalized();
  if (!impl_->Intersect(origin_in_world, d, 1e-9, 1e300, nullptr, &hit)) return std::nullopt;
  return hit.t;
}

double SyntheticScene::Impl::DistanceToSurfaces(const Vec3& p) const {
  double d = std::min({p.x(), room.x() - p.x(), p.y(), room.y() - p.y(), p.z(), room.z() - p.z()});
  for (const Primitive& prim : primitives) d = std::min(d, synth::DistanceToPrimitive(prim, p));
  return d;
}

double SyntheticScene::DistanceToSurfaces(const Eigen::Vector3d& point_in_world) const {
  return impl_->DistanceToSurfaces(point_in_world);
}

}  // namespace s2d
