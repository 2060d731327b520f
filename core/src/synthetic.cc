// Synthetic indoor RGB-D sequences: config, scene generation, hand-held
// trajectories, sensor effects and the TUM-layout writer. Ray casting and
// textures are in synthetic_render.cc.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <thread>

#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/image_io.h"
#include "s2d/core/progress.h"
#include "synthetic_internal.h"

namespace s2d {

using synth::Material;
using synth::Primitive;
using synth::Shape;
using synth::Texture;
using synth::Vec2;
using synth::Vec3;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDepthUnitsPerMetre = 5000;  // TUM depth PNG scale

// mt19937_64 is fully specified by the standard; the distributions of <random>
// are not, so the few needed are written here to keep scenes identical
// across standard libraries.
class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}
  double Uniform() { return (engine_() >> 11) * (1.0 / 9007199254740992.0); }
  double Uniform(double a, double b) { return a + (b - a) * Uniform(); }
  int Int(int a, int b) {  // inclusive
    return a + static_cast<int>(std::min<double>(Uniform() * (b - a + 1), b - a));
  }
  bool Chance(double p) { return Uniform() < p; }
  double Normal() {
    const double u1 = std::max(Uniform(), 1e-300), u2 = Uniform();
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * kPi * u2);
  }
  uint32_t Bits() { return static_cast<uint32_t>(engine_() >> 32); }

 private:
  std::mt19937_64 engine_;
};

// HSV (all in [0, 1]) -> linear RGB albedo.
Vec3 Hsv(double h, double s, double v) {
  h = h - std::floor(h);
  const double c = v * s, hp = h * 6, x = c * (1 - std::abs(std::fmod(hp, 2.0) - 1));
  Vec3 rgb;
  if (hp < 1)
    rgb = {c, x, 0};
  else if (hp < 2)
    rgb = {x, c, 0};
  else if (hp < 3)
    rgb = {0, c, x};
  else if (hp < 4)
    rgb = {0, x, c};
  else if (hp < 5)
    rgb = {x, 0, c};
  else
    rgb = {c, 0, x};
  return rgb + Vec3::Constant(v - c);
}

// A colour near `base` in value and hue.
Vec3 Vary(Rng& rng, const Vec3& base, double amount) {
  const double k = 1 + rng.Uniform(-amount, amount);
  Vec3 c = base * k;
  for (int i = 0; i < 3; ++i) c[i] *= 1 + rng.Uniform(-amount, amount) * 0.4;
  return c.cwiseMax(0.01).cwiseMin(0.95);
}

class SceneBuilder {
 public:
  SceneBuilder(const SynthConfig& config, int seed, SyntheticScene::Impl* scene)
      : config_(config),
        seed_(static_cast<uint64_t>(seed)),
        rng_(0x5EEDull * 1000003ull + seed_),
        s_(*scene) {}

  void Build() {
    s_.config = config_;
    // C++ leaves the order in which a call's arguments are evaluated to the
    // compiler (GCC: last to first, Clang: first to last), so two draws in one
    // call would give each compiler another scene. Every draw here is its own
    // statement, in GCC's order: the scenes all measured numbers were made with.
    const double height = rng_.Uniform(config_.room_height_min_m, config_.room_height_max_m);
    const double depth = rng_.Uniform(config_.room_size_min_m, config_.room_size_max_m);
    const double width = rng_.Uniform(config_.room_size_min_m, config_.room_size_max_m);
    s_.room = Vec3(width, depth, height);
    MakeRoomMaterials();
    MakePath();
    // num_objects = 0 gives a bare room (door and rug count as furniture).
    if (config_.num_objects > 0 && rng_.Chance(0.6)) PlaceDoor();
    for (int i = 0; i < config_.num_objects; ++i) PlaceObject();
    for (int i = 0; i < config_.num_pictures; ++i) PlacePicture();
    if (config_.num_objects > 0) {
      PlaceBaseboards();
      for (int i = rng_.Int(3, 8); i > 0; --i) PlaceWallFixture();
    }
    if (config_.num_objects > 0 && rng_.Chance(0.5)) PlaceRug();
    PlaceLights();
    if (config_.plain_wall_chance > 0) PaintPlainWalls();
  }

 private:
  struct Aabb {
    Vec3 lo, hi;
  };

  int AddMaterial(const Material& m) {
    s_.materials.push_back(m);
    s_.materials.back().seed = rng_.Bits();
    return static_cast<int>(s_.materials.size()) - 1;
  }

  Material Make(Texture t, const Vec3& c1, const Vec3& c2, const Vec3& c3, double scale_m) {
    Material m;
    m.texture = t;
    m.c1 = c1;
    m.c2 = c2;
    m.c3 = c3;
    m.scale_m = scale_m;
    m.angle = rng_.Chance(0.7) ? 0.0 : rng_.Uniform(0, kPi);
    return m;
  }

  // Hsv of uniform draws of value, saturation, hue, in that order (see Build).
  Vec3 RandomHsv(double h_lo, double h_hi, double s_lo, double s_hi, double v_lo, double v_hi) {
    const double v = rng_.Uniform(v_lo, v_hi);
    const double sat = rng_.Uniform(s_lo, s_hi);
    const double h = rng_.Uniform(h_lo, h_hi);
    return Hsv(h, sat, v);
  }
  Vec3 PaleColor() { return RandomHsv(0, 1, 0.03, 0.35, 0.5, 0.85); }
  Vec3 VividColor() { return RandomHsv(0, 1, 0.4, 0.9, 0.3, 0.85); }
  Vec3 WoodColor() { return RandomHsv(0.04, 0.11, 0.4, 0.8, 0.2, 0.6); }
  Vec3 AnyColor() { return rng_.Chance(0.5) ? VividColor() : PaleColor(); }

  // Make(t, c, Vary(c, vary), c3, Uniform(lo, hi)), its draws in GCC's order (see Build).
  int AddVaried(Texture t, const Vec3& c, double vary, const Vec3& c3, double lo, double hi) {
    const double scale = rng_.Uniform(lo, hi);
    const Vec3 varied = Vary(rng_, c, vary);
    return AddMaterial(Make(t, c, varied, c3, scale));
  }
  // The same with AnyColor() as c3.
  int AddVariedWithAccent(Texture t, const Vec3& c, double vary, double lo, double hi) {
    const double scale = rng_.Uniform(lo, hi);
    const Vec3 accent = AnyColor();
    const Vec3 varied = Vary(rng_, c, vary);
    return AddMaterial(Make(t, c, varied, accent, scale));
  }

  int WallMaterial() {
    const Vec3 base = PaleColor();
    switch (rng_.Int(0, 5)) {
      // The draws of each Make(), last argument first (see Build).
      case 0:
        return AddVaried(Texture::kPlaster, base, 0.35, base * 0.5, 0.15, 0.5);
      case 1:
        return AddVariedWithAccent(Texture::kStripes, base, 0.4, 0.05, 0.2);
      case 2: {
        const double scale = rng_.Uniform(0.06, 0.1);
        const Vec3 c3 = Vec3::Constant(rng_.Uniform(0.4, 0.8));
        const Vec3 c2 = Vary(rng_, base, 0.3);
        const Vec3 c1 = RandomHsv(0.0, 0.08, 0.3, 0.7, 0.25, 0.6);
        return AddMaterial(Make(Texture::kBricks, c1, c2, c3, scale));
      }
      case 3:
        return AddVaried(Texture::kTiles, base, 0.25, base * 0.6, 0.1, 0.3);
      case 4:
        return AddVariedWithAccent(Texture::kBlotches, base, 0.4, 0.2, 0.6);
      default:
        return AddVaried(Texture::kCarpet, base, 0.4, base, 0.05, 0.15);
    }
  }

  int FloorMaterial() {
    switch (rng_.Int(0, 3)) {
      case 0: {
        const Vec3 w = WoodColor();
        return AddVaried(Texture::kWood, w, 0.5, w * 0.3, 0.1, 0.22);
      }
      case 1: {
        const Vec3 c = AnyColor();
        const double scale = rng_.Uniform(0.25, 0.6);
        const Vec3 c3 = PaleColor() * 0.7;
        const Vec3 c2 = Vary(rng_, c, 0.4);
        return AddMaterial(Make(Texture::kTiles, c, c2, c3, scale));
      }
      case 2: {
        const Vec3 c = AnyColor();
        const double scale = rng_.Uniform(0.25, 0.5);
        const Vec3 c2 = PaleColor();
        return AddMaterial(Make(Texture::kChecker, c, c2, c, scale));
      }
      default: {
        const Vec3 c = AnyColor();
        return AddVaried(Texture::kCarpet, c, 0.5, c, 0.08, 0.25);
      }
    }
  }

  int FurnitureMaterial() {
    switch (rng_.Int(0, 4)) {
      case 0:
      case 1: {
        const Vec3 w = WoodColor();
        return AddVaried(Texture::kWood, w, 0.5, w * 0.4, 0.06, 0.2);
      }
      case 2: {
        const Vec3 c = AnyColor();
        return AddVaried(Texture::kPlaster, c, 0.4, c * 0.5, 0.05, 0.3);
      }
      case 3: {
        const Vec3 c = AnyColor();
        return AddVariedWithAccent(Texture::kStripes, c, 0.5, 0.03, 0.1);
      }
      default: {
        const Vec3 c = VividColor();
        return AddVariedWithAccent(Texture::kBlotches, c, 0.5, 0.05, 0.25);
      }
    }
  }

  int ObjectMaterial() {
    const Texture kinds[] = {Texture::kPlaster, Texture::kStripes, Texture::kChecker,
                             Texture::kBlotches, Texture::kMosaic};
    const Vec3 c = VividColor();
    const double scale = rng_.Uniform(0.02, 0.08);
    const Vec3 c3 = AnyColor();
    const Vec3 c2 = Vary(rng_, c, 0.6);
    const Texture kind = kinds[rng_.Int(0, 4)];
    return AddMaterial(Make(kind, c, c2, c3, scale));
  }

  int PosterMaterial() {
    const Texture kinds[] = {Texture::kMosaic, Texture::kMosaic, Texture::kStripes,
                             Texture::kBlotches, Texture::kChecker};
    const double scale = rng_.Uniform(0.04, 0.15);
    const Vec3 c3 = AnyColor();
    const Vec3 c2 = VividColor();
    const Vec3 c1 = VividColor();
    const Texture kind = kinds[rng_.Int(0, 4)];
    return AddMaterial(Make(kind, c1, c2, c3, scale));
  }

  void MakeRoomMaterials() {
    s_.floor_material = FloorMaterial();
    const Vec3 ceiling = RandomHsv(0, 1, 0, 0.1, 0.6, 0.85);
    s_.ceiling_material = rng_.Chance(0.5)
                              ? AddVaried(Texture::kTiles, ceiling, 0.1, ceiling * 0.6, 0.5, 0.65)
                              : AddVaried(Texture::kPlaster, ceiling, 0.25, ceiling, 0.3, 0.8);
    const int main_wall = WallMaterial();
    for (int w = 0; w < 4; ++w) s_.wall_materials[w] = main_wall;
    if (rng_.Chance(0.6)) s_.wall_materials[rng_.Int(0, 3)] = WallMaterial();  // accent wall
  }

  // Repaints walls and the ceiling in one flat colour, their own base colour.
  // Its draws come from a generator of its own, after everything else, so the
  // room, the furniture and the path are the same with and without it.
  void PaintPlainWalls() {
    Rng paint_rng(0x9A1Dull * 1000003ull + seed_);
    auto paint = [&](int* material) {
      if (!paint_rng.Chance(config_.plain_wall_chance)) return;
      Material m = s_.materials[*material];
      m.texture = Texture::kPaint;
      m.seed = paint_rng.Bits();
      s_.materials.push_back(m);
      *material = static_cast<int>(s_.materials.size()) - 1;
    };
    for (int& wall : s_.wall_materials) paint(&wall);
    paint(&s_.ceiling_material);
  }

  // Clearance the object placement keeps from the camera path: the configured
  // clearance plus the largest excursion of the hand shake and height sweep.
  double PathMargin() const {
    return config_.min_clearance_m + std::sqrt(3.0) * config_.position_jitter_m + kHeightSweep +
           0.05;
  }

  void MakePath() {
    const double margin = PathMargin();
    const double shift_y = rng_.Uniform(-0.1, 0.1);
    const double shift_x = rng_.Uniform(-0.1, 0.1);
    s_.path_center = Vec2(s_.room.x() / 2, s_.room.y() / 2) +
                     Vec2(shift_x, shift_y) * std::min(s_.room.x(), s_.room.y());
    for (int i = 0; i < 2; ++i) {
      const double to_wall =
          std::min(s_.path_center[i], s_.room[i] - s_.path_center[i]) - margin - 0.06;
      s_.path_axes[i] = std::max(0.05, std::min(rng_.Uniform(0.2, 0.33) * s_.room[i], to_wall));
    }
    s_.path_phase0 = rng_.Uniform(0, 2 * kPi);
    s_.path_direction = rng_.Chance(0.5) ? 1 : -1;
    const double top = std::min(config_.camera_height_max_m, s_.room.z() - margin);
    s_.camera_height = rng_.Uniform(std::min(config_.camera_height_min_m, top), top);
    s_.pitch0 = -rng_.Uniform(5, 25) * kPi / 180;
    s_.yaw_offset = rng_.Uniform(-0.6, 0.6);
    const double rot = config_.rotation_jitter_deg * kPi / 180;
    for (int axis = 0; axis < 6; ++axis) {
      const double amplitude = axis < 3 ? config_.position_jitter_m : rot;
      // Three components whose amplitudes sum to `amplitude`: |jitter| <= amplitude.
      double w[3], sum = 0;
      for (double& x : w) sum += (x = rng_.Uniform(0.3, 1.0));
      for (int k = 0; k < 3; ++k) {
        SyntheticScene::Impl::Sine sine;
        sine.amplitude = amplitude * w[k] / sum;
        sine.frequency_hz = rng_.Uniform(0.15, 0.9);
        sine.phase = rng_.Uniform(0, 2 * kPi);
        s_.jitter[axis].push_back(sine);
      }
    }
    s_.look_sweep = {config_.look_sweep_deg * kPi / 180, rng_.Uniform(0.03, 0.08),
                     rng_.Uniform(0, 2 * kPi)};
    s_.pitch_sweep = {rng_.Uniform(0.02, 0.1), rng_.Uniform(0.04, 0.1), rng_.Uniform(0, 2 * kPi)};
    s_.height_sweep = {kHeightSweep, rng_.Uniform(0.05, 0.12), rng_.Uniform(0, 2 * kPi)};
    // Points of the path (the whole ellipse, at the mean height) that objects must avoid.
    for (int i = 0; i < 72; ++i) {
      const double a = 2 * kPi * i / 72;
      path_points_.emplace_back(s_.path_center.x() + s_.path_axes.x() * std::cos(a),
                                s_.path_center.y() + s_.path_axes.y() * std::sin(a),
                                s_.camera_height);
    }
  }

  Primitive Box(const Vec3& center, const Vec3& half, double yaw, int material,
                int top_material = -1) {
    Primitive p;
    p.shape = Shape::kBox;
    p.world_from_local = Eigen::Translation3d(center) * Eigen::AngleAxisd(yaw, Vec3::UnitZ());
    p.half = half;
    p.material = material;
    p.top_material = top_material < 0 ? material : top_material;
    synth::FinishPrimitive(&p);
    return p;
  }
  Primitive Cylinder(const Vec3& center, double radius, double half_height, int material,
                     int top_material = -1) {
    Primitive p;
    p.shape = Shape::kCylinder;
    p.world_from_local =
        Eigen::Translation3d(center) * Eigen::AngleAxisd(rng_.Uniform(0, 2 * kPi), Vec3::UnitZ());
    p.half = Vec3(radius, radius, half_height);
    p.material = material;
    p.top_material = top_material < 0 ? material : top_material;
    synth::FinishPrimitive(&p);
    return p;
  }
  Primitive Sphere(const Vec3& center, double radius, int material) {
    Primitive p;
    p.shape = Shape::kSphere;
    const double tilt = rng_.Uniform(0, kPi);
    const double spin = rng_.Uniform(0, 2 * kPi);
    p.world_from_local = Eigen::Translation3d(center) * Eigen::AngleAxisd(spin, Vec3::UnitZ()) *
                         Eigen::AngleAxisd(tilt, Vec3::UnitX());
    p.half = Vec3::Constant(radius);
    p.material = material;
    p.top_material = material;
    synth::FinishPrimitive(&p);
    return p;
  }

  static Aabb BoundsOf(const Primitive& p) {
    Aabb b{Vec3::Constant(1e300), Vec3::Constant(-1e300)};
    if (p.shape == Shape::kSphere) {
      return {p.bound_center - Vec3::Constant(p.half.x()),
              p.bound_center + Vec3::Constant(p.half.x())};
    }
    // Box corners (a cylinder's bounding box in its local frame is the same box).
    for (int i = 0; i < 8; ++i) {
      const Vec3 corner((i & 1 ? 1 : -1) * p.half.x(), (i & 2 ? 1 : -1) * p.half.y(),
                        (i & 4 ? 1 : -1) * p.half.z());
      const Vec3 w = p.world_from_local * corner;
      b.lo = b.lo.cwiseMin(w);
      b.hi = b.hi.cwiseMax(w);
    }
    return b;
  }

  // Accepts a group of primitives if it lies inside the room, keeps the path
  // margin and does not overlap earlier groups.
  bool TryAdd(std::vector<Primitive> group, bool check_overlap = true, bool casts_shadow = true) {
    for (Primitive& p : group) p.casts_shadow = casts_shadow;
    Aabb box{Vec3::Constant(1e300), Vec3::Constant(-1e300)};
    for (const Primitive& p : group) {
      const Aabb b = BoundsOf(p);
      box.lo = box.lo.cwiseMin(b.lo);
      box.hi = box.hi.cwiseMax(b.hi);
    }
    for (int i = 0; i < 3; ++i) {
      if (box.lo[i] < -1e-9 || box.hi[i] > s_.room[i] - (i == 2 ? 0.05 : 0.0) + 1e-9) return false;
    }
    const double margin = PathMargin();
    for (const Primitive& p : group) {
      for (const Vec3& q : path_points_) {
        if (synth::DistanceToPrimitive(p, q) < margin) return false;
      }
    }
    if (check_overlap) {
      for (const Aabb& o : groups_) {
        bool overlap = true;
        for (int i = 0; i < 3; ++i)
          overlap = overlap && box.lo[i] < o.hi[i] + 0.02 && o.lo[i] < box.hi[i] + 0.02;
        if (overlap) return false;
      }
      groups_.push_back(box);
    }
    for (const Primitive& p : group) s_.primitives.push_back(p);
    return true;
  }

  // Small things on a horizontal surface of half size (hx, hy) at height z,
  // centred at `center` with `yaw`.
  void AddItemsOnTop(std::vector<Primitive>* group, const Vec2& center, double hx, double hy,
                     double yaw, double z, int count) {
    std::vector<std::pair<Vec2, double>> placed;
    for (int i = 0; i < count; ++i) {
      const double r = rng_.Uniform(0.04, std::min({0.16, hx, hy}));
      if (hx - r < 0.02 || hy - r < 0.02) continue;
      const double local_y = rng_.Uniform(-hy + r, hy - r);
      const Vec2 local(rng_.Uniform(-hx + r, hx - r), local_y);
      bool free = true;
      for (const auto& [c, pr] : placed) free = free && (c - local).norm() > r + pr + 0.01;
      if (!free) continue;
      placed.emplace_back(local, r);
      const Vec2 w = center + Eigen::Rotation2Dd(yaw) * local;
      const int material = ObjectMaterial();
      switch (rng_.Int(0, 2)) {
        case 0: {
          const double h = rng_.Uniform(0.03, 0.2);
          group->push_back(Box(Vec3(w.x(), w.y(), z + h), Vec3(r * 0.7, r * 0.7, h),
                               yaw + rng_.Uniform(-0.5, 0.5), material));
          break;
        }
        case 1: {
          const double h = rng_.Uniform(0.04, 0.18);
          group->push_back(
              Cylinder(Vec3(w.x(), w.y(), z + h), r * 0.8, h, material, ObjectMaterial()));
          break;
        }
        default:
          group->push_back(Sphere(Vec3(w.x(), w.y(), z + r), r, material));
      }
    }
  }

  // Wall index w: 0 x = 0, 1 x = max, 2 y = 0, 3 y = max. Returns the centre of a
  // box of size (along wall, depth, height) standing against wall w at position
  // `along`, and its yaw (local x along the wall).
  void WallFrame(int w, double along, double depth, Vec2* center, double* yaw) const {
    switch (w) {
      case 0:
        *center = Vec2(depth / 2 + 0.005, along);
        *yaw = kPi / 2;
        break;
      case 1:
        *center = Vec2(s_.room.x() - depth / 2 - 0.005, along);
        *yaw = kPi / 2;
        break;
      case 2:
        *center = Vec2(along, depth / 2 + 0.005);
        *yaw = 0;
        break;
      default:
        *center = Vec2(along, s_.room.y() - depth / 2 - 0.005);
        *yaw = 0;
        break;
    }
  }
  double WallLength(int w) const { return w < 2 ? s_.room.y() : s_.room.x(); }
  // Unit vector from wall w into the room.
  static Vec2 WallInward(int w) {
    const Vec2 n[4] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
    return n[w];
  }

  // An open bookshelf against a wall: sides, back, boards and rows of books
  // (one box per row, its front face striped like book spines).
  void PlaceBookshelf() {
    for (int attempt = 0; attempt < 20; ++attempt) {
      const int w = rng_.Int(0, 3);
      const double a = rng_.Uniform(0.6, 1.6), b = rng_.Uniform(0.25, 0.4);
      const double c = rng_.Uniform(1.0, 2.2), th = rng_.Uniform(0.015, 0.03);
      if (WallLength(w) < a + 0.1) continue;
      const double along = rng_.Uniform(a / 2 + 0.02, WallLength(w) - a / 2 - 0.02);
      Vec2 center;
      double yaw;
      WallFrame(w, along, b, &center, &yaw);
      const Vec2 inward = WallInward(w), along_dir(-inward.y(), inward.x());
      auto at = [&](double x_along, double x_in, double z) {
        const Vec2 p = center + along_dir * x_along + inward * x_in;
        return Vec3(p.x(), p.y(), z);
      };
      std::vector<Primitive> group;
      const int wood = FurnitureMaterial();
      group.push_back(Box(at(-a / 2 + th / 2, 0, c / 2), Vec3(th / 2, b / 2, c / 2), yaw, wood));
      group.push_back(Box(at(a / 2 - th / 2, 0, c / 2), Vec3(th / 2, b / 2, c / 2), yaw, wood));
      group.push_back(
          Box(at(0, -b / 2 + th / 2, c / 2), Vec3(a / 2 - th, th / 2, c / 2), yaw, wood));
      const int levels = std::max(2, static_cast<int>(c / rng_.Uniform(0.3, 0.42)));
      const double gap = c / levels;
      for (int i = 0; i <= levels; ++i) {
        const double z = std::clamp(i * gap, th / 2, c - th / 2);
        group.push_back(Box(at(0, th / 2, z), Vec3(a / 2 - th, b / 2 - th / 2, th / 2), yaw, wood));
        if (i == levels || rng_.Chance(0.15)) continue;
        const double book_h = rng_.Uniform(0.55, 0.9) * (gap - th),
                     book_d = (b - th) * rng_.Uniform(0.6, 0.9);
        const double len = (a - 2 * th) * rng_.Uniform(0.5, 0.98);
        const double x0 = rng_.Uniform(-(a / 2 - th) + len / 2, (a / 2 - th) - len / 2);
        const double spine_scale = rng_.Uniform(0.02, 0.045);
        const Vec3 c3 = AnyColor();
        const Vec3 c2 = VividColor();
        const Vec3 c1 = VividColor();
        const Material spines = Make(Texture::kStripes, c1, c2, c3, spine_scale);
        const int books = AddMaterial(spines);
        Material tops = spines;
        tops.texture = Texture::kPlaster;
        group.push_back(Box(at(x0, -b / 2 + th + book_d / 2, z + th / 2 + book_h / 2),
                            Vec3(len / 2, book_d / 2, book_h / 2), yaw, books, AddMaterial(tops)));
        s_.materials[books].angle = 0;  // vertical spines
      }
      if (TryAdd(group)) return;
    }
  }

  void PlaceWallUnit() {
    for (int attempt = 0; attempt < 20; ++attempt) {
      const int w = rng_.Int(0, 3);
      const double a = rng_.Uniform(0.5, 1.8), b = rng_.Uniform(0.3, 0.65);
      const double c = rng_.Chance(0.5) ? rng_.Uniform(0.4, 1.1) : rng_.Uniform(1.2, 2.2);
      if (WallLength(w) < a + 0.1) continue;
      const double along = rng_.Uniform(a / 2 + 0.02, WallLength(w) - a / 2 - 0.02);
      Vec2 center;
      double yaw;
      WallFrame(w, along, b, &center, &yaw);
      std::vector<Primitive> group;
      const int body = FurnitureMaterial();
      group.push_back(
          Box(Vec3(center.x(), center.y(), c / 2), Vec3(a / 2, b / 2, c / 2), yaw, body));
      // Doors or drawers on the front: thin panels with their own colour and a handle.
      const int doors = rng_.Int(0, 3);
      const int panel = rng_.Chance(0.5) ? FurnitureMaterial() : body;
      const int handle = ObjectMaterial();
      const Vec2 inward = WallInward(w);
      const Vec2 along_dir(-inward.y(), inward.x());
      for (int k = 0; k < doors; ++k) {
        const double pw = a / doors;
        const Vec2 pc = center + inward * (b / 2 + 0.008) + along_dir * (-a / 2 + pw * (k + 0.5));
        const double pz = c * 0.5, ph = c * 0.45;
        group.push_back(Box(Vec3(pc.x(), pc.y(), pz), Vec3(pw / 2 - 0.02, 0.008, ph), yaw, panel));
        const Vec2 hc = pc + inward * 0.02 + along_dir * (pw / 2 - 0.08) * (k % 2 ? -1 : 1);
        group.push_back(Box(Vec3(hc.x(), hc.y(), pz), Vec3(0.012, 0.012, std::min(0.08, ph * 0.5)),
                            yaw, handle));
      }
      if (c < 1.3) AddItemsOnTop(&group, center, a / 2, b / 2, yaw, c, rng_.Int(0, 3));
      if (TryAdd(group)) return;
    }
  }

  void PlaceTable() {
    for (int attempt = 0; attempt < 20; ++attempt) {
      const double w = rng_.Uniform(0.6, 1.6), d = rng_.Uniform(0.5, 1.0);
      const double h = rng_.Uniform(0.65, 0.8), thick = rng_.Uniform(0.03, 0.06);
      const double center_y = rng_.Uniform(0, s_.room.y());
      const Vec2 center(rng_.Uniform(0, s_.room.x()), center_y);
      const double yaw = rng_.Uniform(0, kPi);
      std::vector<Primitive> group;
      const int top = FurnitureMaterial();
      const int legs = rng_.Chance(0.5) ? top : FurnitureMaterial();
      group.push_back(Box(Vec3(center.x(), center.y(), h - thick / 2),
                          Vec3(w / 2, d / 2, thick / 2), yaw, top));
      const double leg = rng_.Uniform(0.02, 0.04);
      const bool round_legs = rng_.Chance(0.4);
      for (int k = 0; k < 4; ++k) {
        const Vec2 local((k & 1 ? 1 : -1) * (w / 2 - 0.06), (k & 2 ? 1 : -1) * (d / 2 - 0.06));
        const Vec2 lc = center + Eigen::Rotation2Dd(yaw) * local;
        const double lh = (h - thick) / 2;
        group.push_back(round_legs ? Cylinder(Vec3(lc.x(), lc.y(), lh), leg, lh, legs)
                                   : Box(Vec3(lc.x(), lc.y(), lh), Vec3(leg, leg, lh), yaw, legs));
      }
      AddItemsOnTop(&group, center, w / 2, d / 2, yaw, h, rng_.Int(1, 4));
      if (TryAdd(group)) return;
    }
  }

  void PlaceFloorThing() {
    for (int attempt = 0; attempt < 20; ++attempt) {
      const double c_y = rng_.Uniform(0, s_.room.y());
      const Vec2 c(rng_.Uniform(0, s_.room.x()), c_y);
      std::vector<Primitive> group;
      const int kind = rng_.Int(0, 5);
      if (kind <= 1) {  // crate, maybe with a second one on top
        const double half_z = rng_.Uniform(0.15, 0.4);
        const double half_y = rng_.Uniform(0.15, 0.45);
        const Vec3 half(rng_.Uniform(0.15, 0.45), half_y, half_z);
        const double yaw = rng_.Uniform(0, kPi);
        group.push_back(Box(Vec3(c.x(), c.y(), half.z()), half, yaw,
                            rng_.Chance(0.5) ? FurnitureMaterial() : ObjectMaterial()));
        if (rng_.Chance(0.4)) {
          const double shrink_z = rng_.Uniform(0.6, 1.0);
          const double shrink_y = rng_.Uniform(0.5, 0.9);
          const Vec3 h2 = half.cwiseProduct(Vec3(rng_.Uniform(0.5, 0.9), shrink_y, shrink_z));
          const int material = ObjectMaterial();
          group.push_back(Box(Vec3(c.x(), c.y(), 2 * half.z() + h2.z()), h2,
                              yaw + rng_.Uniform(-0.4, 0.4), material));
        }
      } else if (kind == 2) {  // bin / stool / drum
        const double r = rng_.Uniform(0.1, 0.35), h = rng_.Uniform(0.15, 0.6);
        const int top = ObjectMaterial();
        group.push_back(Cylinder(Vec3(c.x(), c.y(), h), r, h, ObjectMaterial(), top));
      } else if (kind == 3) {  // pillar, floor to ceiling
        const double r = rng_.Uniform(0.12, 0.3);
        group.push_back(Cylinder(Vec3(c.x(), c.y(), (s_.room.z() - 0.05) / 2), r,
                                 (s_.room.z() - 0.05) / 2, WallMaterial()));
      } else if (kind == 4) {  // ball
        const double r = rng_.Uniform(0.1, 0.35);
        group.push_back(Sphere(Vec3(c.x(), c.y(), r), r, ObjectMaterial()));
      } else {  // floor lamp: base, pole, shade
        const double pole_h = rng_.Uniform(1.2, 1.7);
        const int metal = ObjectMaterial();
        group.push_back(Cylinder(Vec3(c.x(), c.y(), 0.015), 0.15, 0.015, metal));
        group.push_back(Cylinder(Vec3(c.x(), c.y(), pole_h / 2), 0.015, pole_h / 2, metal));
        const double shade = rng_.Uniform(0.12, 0.22);
        if (rng_.Chance(0.5)) {
          group.push_back(
              Sphere(Vec3(c.x(), c.y(), pole_h + shade * 0.8), shade, ObjectMaterial()));
        } else {
          group.push_back(Cylinder(Vec3(c.x(), c.y(), pole_h + shade * 0.6), shade, shade * 0.6,
                                   ObjectMaterial()));
        }
      }
      if (TryAdd(group)) return;
    }
  }

  void PlaceObject() {
    const double r = rng_.Uniform();
    if (r < 0.3) {
      PlaceWallUnit();
    } else if (r < 0.45) {
      PlaceBookshelf();
    } else if (r < 0.65) {
      PlaceTable();
    } else {
      PlaceFloorThing();
    }
  }

  void PlaceDoor() {
    for (int attempt = 0; attempt < 10; ++attempt) {
      const int w = rng_.Int(0, 3);
      const double width = rng_.Uniform(0.8, 0.95),
                   height = std::min(rng_.Uniform(1.95, 2.1), s_.room.z() - 0.2);
      if (WallLength(w) < width + 0.3) continue;
      const double along = rng_.Uniform(width / 2 + 0.1, WallLength(w) - width / 2 - 0.1);
      Vec2 center;
      double yaw;
      WallFrame(w, along, 0.03, &center, &yaw);
      std::vector<Primitive> group;
      const int door = FurnitureMaterial();
      group.push_back(Box(Vec3(center.x(), center.y(), height / 2),
                          Vec3(width / 2, 0.015, height / 2), yaw, door));
      const Vec2 knob = center + WallInward(w) * 0.04 +
                        Vec2(-WallInward(w).y(), WallInward(w).x()) * (width / 2 - 0.08);
      group.push_back(Sphere(Vec3(knob.x(), knob.y(), 1.0), 0.03, ObjectMaterial()));
      if (TryAdd(group)) return;
    }
  }

  void PlacePicture() {
    for (int attempt = 0; attempt < 10; ++attempt) {
      const int w = rng_.Int(0, 3);
      const double width = rng_.Uniform(0.3, 1.4), height = rng_.Uniform(0.3, 1.0);
      if (WallLength(w) < width + 0.2) continue;
      const double z_lo = std::max(1.0, height / 2 + 0.9), z_hi = s_.room.z() - height / 2 - 0.25;
      if (z_hi < z_lo) continue;
      const double z = rng_.Uniform(z_lo, z_hi);
      const double along = rng_.Uniform(width / 2 + 0.05, WallLength(w) - width / 2 - 0.05);
      Vec2 center;
      double yaw;
      const double thick = rng_.Uniform(0.015, 0.03);
      WallFrame(w, along, thick, &center, &yaw);
      std::vector<Primitive> group;
      const int frame = rng_.Chance(0.5)
                            ? FurnitureMaterial()
                            : AddMaterial(Make(Texture::kPlaster, Vec3::Constant(0.05),
                                               Vec3::Constant(0.12), Vec3::Constant(0.1), 0.1));
      group.push_back(
          Box(Vec3(center.x(), center.y(), z), Vec3(width / 2, thick / 2, height / 2), yaw, frame));
      const double border = rng_.Uniform(0.02, 0.06);
      const Vec2 canvas = center + WallInward(w) * 0.004;
      group.push_back(Box(Vec3(canvas.x(), canvas.y(), z),
                          Vec3(width / 2 - border, thick / 2, height / 2 - border), yaw,
                          PosterMaterial()));
      if (TryAdd(group, true, false)) return;
    }
  }

  int AddPlasterOfPaleColours() {
    const Vec3 c3 = PaleColor();
    const Vec3 c2 = PaleColor();
    const Vec3 c1 = PaleColor();
    return AddMaterial(Make(Texture::kPlaster, c1, c2, c3, 0.3));
  }

  // Skirting boards along the walls (under the furniture: no overlap test).
  void PlaceBaseboards() {
    const double h = rng_.Uniform(0.05, 0.14), th = rng_.Uniform(0.01, 0.02);
    const int material =
        rng_.Chance(0.5)
            ? FurnitureMaterial()
            : AddPlasterOfPaleColours();
    for (int w = 0; w < 4; ++w) {
      Vec2 center;
      double yaw;
      WallFrame(w, WallLength(w) / 2, th, &center, &yaw);
      TryAdd({Box(Vec3(center.x(), center.y(), h / 2),
                  Vec3(WallLength(w) / 2 - 0.006, th / 2, h / 2), yaw, material)},
             false, false);
    }
  }

  // Light switches and sockets: small plates with a darker insert.
  void PlaceWallFixture() {
    for (int attempt = 0; attempt < 10; ++attempt) {
      const int w = rng_.Int(0, 3);
      const double size = rng_.Uniform(0.07, 0.12);
      const double z = rng_.Chance(0.5) ? rng_.Uniform(0.25, 0.4) : rng_.Uniform(1.0, 1.2);
      const double along = rng_.Uniform(0.2, WallLength(w) - 0.2);
      Vec2 center;
      double yaw;
      WallFrame(w, along, 0.012, &center, &yaw);
      const Vec3 plate = RandomHsv(0, 1, 0, 0.15, 0.6, 0.9);
      const int plate_material = AddMaterial(Make(Texture::kPlaster, plate, plate, plate, 0.05));
      const int insert_material =
          AddMaterial(Make(Texture::kPlaster, plate * 0.3, plate * 0.2, plate * 0.2, 0.05));
      const Vec2 front = center + WallInward(w) * 0.004;
      if (TryAdd({Box(Vec3(center.x(), center.y(), z), Vec3(size / 2, 0.006, size / 2), yaw,
                      plate_material),
                  Box(Vec3(front.x(), front.y(), z), Vec3(size / 5, 0.006, size / 4), yaw,
                      insert_material)},
                 true, false)) {
        return;
      }
    }
  }

  void PlaceRug() {
    const double w = rng_.Uniform(1.0, 0.8 * s_.room.x()), d = rng_.Uniform(1.0, 0.8 * s_.room.y());
    const double shift_y = rng_.Uniform(-0.3, 0.3);
    const Vec2 c = s_.path_center + Vec2(rng_.Uniform(-0.3, 0.3), shift_y);
    int material = 0;
    if (rng_.Chance(0.5)) {
      material = PosterMaterial();
    } else {
      const double scale = rng_.Uniform(0.05, 0.2);
      const Vec3 c3 = PaleColor();
      const Vec3 c2 = AnyColor();
      const Vec3 c1 = VividColor();
      material = AddMaterial(Make(Texture::kStripes, c1, c2, c3, scale));
    }
    // A rug lies under furniture: no overlap test, only the room bounds.
    TryAdd({Box(Vec3(c.x(), c.y(), 0.004), Vec3(w / 2, d / 2, 0.004), rng_.Uniform(-0.3, 0.3),
                material)},
           false, false);
  }

  void PlaceLights() {
    const int n = rng_.Int(1, config_.max_lights);
    s_.ambient = rng_.Uniform(0.12, 0.25);
    for (int i = 0; i < n; ++i) {
      synth::Light light;
      for (int attempt = 0; attempt < 20; ++attempt) {
        const double below_ceiling = rng_.Uniform(0.15, 0.35);
        const double y = rng_.Uniform(0.2, 0.8) * s_.room.y();
        light.position_in_world =
            Vec3(rng_.Uniform(0.2, 0.8) * s_.room.x(), y, s_.room.z() - below_ceiling);
        if (s_.DistanceToSurfaces(light.position_in_world) > 0.1) break;
      }
      // Brighter lights for bigger rooms, shared among the lights.
      light.power = rng_.Uniform(2.5, 4.0) * (0.5 + 0.1 * s_.room.x() * s_.room.y() / 4) /
                    std::sqrt(static_cast<double>(n));
      s_.lights.push_back(light);
    }
  }

  static constexpr double kHeightSweep = 0.06;  // metres, slow up/down of the hand
  const SynthConfig& config_;
  uint64_t seed_;
  Rng rng_;
  SyntheticScene::Impl& s_;
  std::vector<Vec3> path_points_;
  std::vector<Aabb> groups_;
};

double SumOfSines(const std::vector<SyntheticScene::Impl::Sine>& sines, double t) {
  double sum = 0;
  for (const auto& s : sines) sum += s.amplitude * std::sin(2 * kPi * s.frequency_hz * t + s.phase);
  return sum;
}
double SineAt(const SyntheticScene::Impl::Sine& s, double t) {
  return s.amplitude * std::sin(2 * kPi * s.frequency_hz * t + s.phase);
}

}  // namespace

void SynthConfig::Check() const {
  const char* c = "synth";
  CheckField(num_frames >= 1, c, "num_frames", num_frames, "must be >= 1");
  CheckField(fps > 0, c, "fps", fps, "must be > 0");
  CheckField(width >= 8 && width <= 8192, c, "width", width, "must be in [8, 8192]");
  CheckField(height >= 8 && height <= 8192, c, "height", height, "must be in [8, 8192]");
  CheckField(min_clearance_m >= 0.1 && min_clearance_m <= 1.5, c, "min_clearance_m",
             min_clearance_m, "must be in [0.1, 1.5] metres");
  CheckField(position_jitter_m >= 0 && position_jitter_m <= 0.2, c, "position_jitter_m",
             position_jitter_m, "must be in [0, 0.2] metres");
  CheckField(room_size_min_m >= 2 * min_clearance_m + 1.5, c, "room_size_min_m", room_size_min_m,
             "must be >= 2 * min_clearance_m + 1.5 (room for the camera path)");
  CheckField(room_size_max_m >= room_size_min_m && room_size_max_m <= 50, c, "room_size_max_m",
             room_size_max_m, "must be in [room_size_min_m, 50]");
  CheckField(camera_height_min_m >= min_clearance_m + 0.3, c, "camera_height_min_m",
             camera_height_min_m, "must be >= min_clearance_m + 0.3");
  CheckField(camera_height_max_m >= camera_height_min_m, c, "camera_height_max_m",
             camera_height_max_m, "must be >= camera_height_min_m");
  CheckField(room_height_min_m >= camera_height_max_m + min_clearance_m + 0.3, c,
             "room_height_min_m", room_height_min_m,
             "must be >= camera_height_max_m + min_clearance_m + 0.3");
  CheckField(room_height_max_m >= room_height_min_m && room_height_max_m <= 20, c,
             "room_height_max_m", room_height_max_m, "must be in [room_height_min_m, 20]");
  CheckField(num_objects >= 0 && num_objects <= 200, c, "num_objects", num_objects,
             "must be in [0, 200]");
  CheckField(num_pictures >= 0 && num_pictures <= 50, c, "num_pictures", num_pictures,
             "must be in [0, 50]");
  CheckField(max_lights >= 1 && max_lights <= 8, c, "max_lights", max_lights, "must be in [1, 8]");
  CheckField(plain_wall_chance >= 0 && plain_wall_chance <= 1, c, "plain_wall_chance",
             plain_wall_chance, "must be in [0, 1]");
  CheckField(camera_speed_mps >= 0 && camera_speed_mps <= 5, c, "camera_speed_mps",
             camera_speed_mps, "must be in [0, 5] m/s");
  CheckField(rotation_jitter_deg >= 0 && rotation_jitter_deg <= 30, c, "rotation_jitter_deg",
             rotation_jitter_deg, "must be in [0, 30] degrees");
  CheckField(look_sweep_deg >= 0 && look_sweep_deg <= 90, c, "look_sweep_deg", look_sweep_deg,
             "must be in [0, 90] degrees");
  CheckField(depth_noise_std_m >= 0 && depth_noise_std_m <= 0.5, c, "depth_noise_std_m",
             depth_noise_std_m, "must be in [0, 0.5] metres");
  CheckField(image_noise_std >= 0 && image_noise_std <= 100, c, "image_noise_std", image_noise_std,
             "must be in [0, 100]");
  CheckField(blur_sigma_px >= 0 && blur_sigma_px <= 20, c, "blur_sigma_px", blur_sigma_px,
             "must be in [0, 20] px");
  CheckField(max_depth_m >= 0, c, "max_depth_m", max_depth_m, "must be >= 0 (0 = off)");
  CheckField(num_threads >= 1 && num_threads <= 256, c, "num_threads", num_threads,
             "must be in [1, 256]");
}

PinholeCamera SynthConfig::Camera() const {
  return PinholeCamera::NyuColorUndistorted().Resized(width, height);
}

void SynthConfig::EnableSensorEffects() {
  depth_noise_std_m = 0.0015;  // ~1.5 mm at 1 m, 2.4 cm at 4 m (Kinect-like z^2 growth)
  depth_edge_holes = true;
  image_noise_std = 3;
  blur_sigma_px = 0.7;
}

SyntheticScene SyntheticScene::Generate(const SynthConfig& config, int seed) {
  config.Check();
  auto impl = std::make_shared<Impl>();
  impl->seed = seed;
  SceneBuilder(config, seed, impl.get()).Build();
  impl->BuildLightBuffers();
  SyntheticScene scene;
  scene.impl_ = std::move(impl);
  return scene;
}

Eigen::Vector3d SyntheticScene::RoomSize() const { return impl_->room; }
int SyntheticScene::NumPrimitives() const { return static_cast<int>(impl_->primitives.size()); }
int SyntheticScene::NumLights() const { return static_cast<int>(impl_->lights.size()); }

Eigen::Isometry3d SyntheticScene::Impl::PoseAt(double t) const {
  const double mean_axis = 0.5 * (path_axes.x() + path_axes.y());
  // In small rooms the orbit would turn the view fast: cap its rate (VO-friendly).
  constexpr double kMaxOrbitRate = 0.5;  // rad/s
  const double rate = std::min(config.camera_speed_mps / mean_axis, kMaxOrbitRate);
  const double phase = path_phase0 + path_direction * rate * t;
  Vec3 position(path_center.x() + path_axes.x() * std::cos(phase),
                path_center.y() + path_axes.y() * std::sin(phase),
                camera_height + SineAt(height_sweep, t));
  for (int i = 0; i < 3; ++i) position[i] += SumOfSines(jitter[i], t);
  // Look towards the room centre (across the room, at the furniture on the far
  // side), with a slow look-around and the hand's rotation shake.
  // The ellipse angle + pi points (for a circle exactly) at the centre; unlike the
  // direction to the centre it turns at a bounded rate even on thin ellipses.
  const double yaw = phase + kPi + yaw_offset + SineAt(look_sweep, t) + SumOfSines(jitter[3], t);
  const double pitch = pitch0 + SineAt(pitch_sweep, t) + SumOfSines(jitter[4], t);
  const double roll = SumOfSines(jitter[5], t);
  const Vec3 forward(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw),
                     std::sin(pitch));
  const Vec3 right = forward.cross(Vec3::UnitZ()).normalized();
  const Vec3 down = forward.cross(right);
  Eigen::Matrix3d world_from_cam_rot;
  world_from_cam_rot << right, down, forward;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = world_from_cam_rot * Eigen::AngleAxisd(roll, Vec3::UnitZ()).toRotationMatrix();
  pose.translation() = position;
  return pose;
}

Trajectory SyntheticScene::MakeTrajectory(const SynthConfig& config) const {
  config.Check();
  Trajectory trajectory;
  trajectory.reserve(config.num_frames);
  for (int i = 0; i < config.num_frames; ++i) {
    StampedPose pose;
    pose.timestamp = i / config.fps;
    pose.world_from_cam = impl_->PoseAt(pose.timestamp);
    trajectory.push_back(pose);
  }
  return trajectory;
}

void ApplySensorEffects(const SynthConfig& config, uint64_t seed, RgbdFrame* frame) {
  Rng rng(seed * 0x9E3779B97F4A7C15ull + 12345);
  cv::Mat& depth = frame->depth;
  if (config.depth_edge_holes && !depth.empty()) {
    // Kinect loses depth on the far side of occluding edges (the projector's
    // shadow); drop pixels much farther than a 4-neighbour, then grow the holes
    // by a pixel at random.
    cv::Mat hole(depth.size(), CV_8U, cv::Scalar(0));
    for (int y = 0; y < depth.rows; ++y) {
      for (int x = 0; x < depth.cols; ++x) {
        const float z = depth.at<float>(y, x);
        if (z <= 0) continue;
        const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
        for (int k = 0; k < 4; ++k) {
          if (nx[k] < 0 || ny[k] < 0 || nx[k] >= depth.cols || ny[k] >= depth.rows) continue;
          const float zn = depth.at<float>(ny[k], nx[k]);
          if (zn > 0 && z - zn > 0.04f * z) hole.at<uint8_t>(y, x) = 255;
        }
      }
    }
    cv::Mat grown;
    cv::dilate(hole, grown, cv::Mat::ones(3, 3, CV_8U));
    for (int y = 0; y < depth.rows; ++y) {
      for (int x = 0; x < depth.cols; ++x) {
        if (hole.at<uint8_t>(y, x) || (grown.at<uint8_t>(y, x) && rng.Chance(0.5)))
          depth.at<float>(y, x) = 0;
      }
    }
  }
  if ((config.depth_noise_std_m > 0 || config.max_depth_m > 0) && !depth.empty()) {
    for (int y = 0; y < depth.rows; ++y) {
      float* row = depth.ptr<float>(y);
      for (int x = 0; x < depth.cols; ++x) {
        if (row[x] <= 0) continue;
        if (config.max_depth_m > 0 && row[x] > config.max_depth_m) {
          row[x] = 0;
          continue;
        }
        if (config.depth_noise_std_m > 0) {
          const double z = row[x];
          row[x] = static_cast<float>(
              std::max(1e-3, z + config.depth_noise_std_m * z * z * rng.Normal()));
        }
      }
    }
  }
  if (config.blur_sigma_px > 0) {
    cv::GaussianBlur(frame->rgb, frame->rgb, cv::Size(0, 0), config.blur_sigma_px);
  }
  if (config.image_noise_std > 0) {
    for (int y = 0; y < frame->rgb.rows; ++y) {
      uint8_t* row = frame->rgb.ptr<uint8_t>(y);
      for (int x = 0; x < frame->rgb.cols * 3; ++x) {
        row[x] = cv::saturate_cast<uint8_t>(row[x] + config.image_noise_std * rng.Normal());
      }
    }
  }
}

SynthSummary WriteSyntheticSequence(const SynthConfig& config, const std::string& out_dir) {
  config.Check();
  const auto start = std::chrono::steady_clock::now();
  const SyntheticScene scene = SyntheticScene::Generate(config, config.seed);
  const Trajectory trajectory = scene.MakeTrajectory(config);
  const PinholeCamera camera = config.Camera();
  MakeDirectories(JoinPath(out_dir, "rgb"));
  MakeDirectories(JoinPath(out_dir, "depth"));
  auto stamp = [](double t) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.6f", t);
    return std::string(buf);
  };

  const int n = config.num_frames;
  std::vector<double> min_depth(n, std::numeric_limits<double>::infinity()), max_depth(n, 0);
  std::vector<size_t> valid(n, 0);
  std::atomic<int> next{0};
  std::mutex mutex;
  int done = 0;
  std::string error;
  ProgressBar progress("synth", n);
  // Whole frames per worker: rendering and PNG encoding both run in parallel.
  auto worker = [&]() {
    for (int i = next++; i < n; i = next++) {
      try {
        RgbdFrame frame = scene.Render(camera, trajectory[i].world_from_cam, 1);
        ApplySensorEffects(config, static_cast<uint64_t>(config.seed) * 1000003ull + i, &frame);
        for (int y = 0; y < frame.depth.rows; ++y) {
          const float* row = frame.depth.ptr<float>(y);
          for (int x = 0; x < frame.depth.cols; ++x) {
            if (row[x] <= 0) continue;
            ++valid[i];
            min_depth[i] = std::min<double>(min_depth[i], row[x]);
            max_depth[i] = std::max<double>(max_depth[i], row[x]);
          }
        }
        const std::string name = stamp(trajectory[i].timestamp) + ".png";
        WriteRgb(JoinPath(out_dir, "rgb/" + name), frame.rgb);
        WriteDepth16(JoinPath(out_dir, "depth/" + name), frame.depth, kDepthUnitsPerMetre);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(mutex);
        if (error.empty()) error = e.what();
        next = n;
        return;
      }
      std::lock_guard<std::mutex> lock(mutex);
      progress.Update(++done);
    }
  };
  std::vector<std::thread> threads;
  for (int i = 0; i < std::min(config.num_threads, n); ++i) threads.emplace_back(worker);
  for (auto& t : threads) t.join();
  if (!error.empty()) throw Error(out_dir + ": writing the synthetic sequence failed: " + error);
  progress.Finish();

  std::ostringstream rgb_txt, depth_txt;
  rgb_txt << "# color images\n# s2d synthetic sequence, seed " << config.seed
          << "\n# timestamp filename\n";
  depth_txt << "# depth maps (16-bit PNG, metres * " << kDepthUnitsPerMetre
            << ")\n# s2d synthetic sequence, seed " << config.seed << "\n# timestamp filename\n";
  for (const StampedPose& p : trajectory) {
    const std::string t = stamp(p.timestamp);
    rgb_txt << t << " rgb/" << t << ".png\n";
    depth_txt << t << " depth/" << t << ".png\n";
  }
  AtomicWriteText(JoinPath(out_dir, "rgb.txt"), rgb_txt.str());
  AtomicWriteText(JoinPath(out_dir, "depth.txt"), depth_txt.str());
  WriteTumTrajectory(JoinPath(out_dir, "groundtruth.txt"), trajectory);
  std::ostringstream intrinsics;
  intrinsics.precision(17);
  intrinsics << camera.fx() << " " << camera.fy() << " " << camera.cx() << " " << camera.cy() << " "
             << camera.width() << " " << camera.height() << "\n";
  AtomicWriteText(JoinPath(out_dir, "intrinsics.txt"), intrinsics.str());

  SynthSummary summary;
  summary.frames = n;
  summary.room_size_m = scene.RoomSize();
  summary.num_primitives = scene.NumPrimitives();
  summary.num_lights = scene.NumLights();
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  summary.frames_per_second = n / std::max(summary.seconds, 1e-9);
  summary.min_depth_m = *std::min_element(min_depth.begin(), min_depth.end());
  summary.max_depth_m = *std::max_element(max_depth.begin(), max_depth.end());
  if (!std::isfinite(summary.min_depth_m)) summary.min_depth_m = 0;
  size_t total_valid = 0;
  for (size_t v : valid) total_valid += v;
  summary.valid_depth_fraction = static_cast<double>(total_valid) /
                                 (static_cast<double>(n) * camera.width() * camera.height());
  return summary;
}

}  // namespace s2d
