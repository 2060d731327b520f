#pragma once
// Internals of the synthetic renderer shared by synthetic.cc (scene generation,
// trajectories, writing) and synthetic_render.cc (ray casting, textures, shading).
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "s2d/core/synthetic.h"

namespace s2d::synth {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

enum class Texture {
  kPlaster,   // smooth fractal noise between two colours
  kWood,      // planks with grain
  kTiles,     // square tiles with grout, per-tile colour variation
  kChecker,   // tiles without grout
  kStripes,   // stripes of varying width and colour (wallpaper, fabric)
  kBlotches,  // large blotches plus small spots
  kBricks,    // brick bond with mortar
  kMosaic,    // Voronoi cells of palette colours (posters, rugs)
  kCarpet,    // fine noise with a coarse pattern
  kPaint,     // one flat colour: nothing for a corner detector (a plain painted wall)
};

struct Material {
  Texture texture = Texture::kPlaster;
  Vec3 c1{0.5, 0.5, 0.5}, c2{0.4, 0.4, 0.4}, c3{0.2, 0.2, 0.2};  // linear RGB albedo
  double scale_m = 0.2;  // characteristic feature size, metres
  double angle = 0;      // rotation of the pattern in surface coordinates, radians
  uint32_t seed = 0;
};

enum class Shape { kBox, kCylinder, kSphere };

// An object in its local frame: box [-h, h]^3 (h = half), cylinder along local z
// (radius half.x, half height half.z), sphere (radius half.x).
struct Primitive {
  Shape shape = Shape::kBox;
  Eigen::Isometry3d world_from_local = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d local_from_world = Eigen::Isometry3d::Identity();
  Vec3 half{0.5, 0.5, 0.5};
  int material = 0;      // sides
  int top_material = 0;  // box +z face, cylinder caps
  // Flat things on a wall or the floor (pictures, rugs, skirting) shadow only a
  // band a few millimetres wide; skipping them keeps the shadow rays cheap.
  bool casts_shadow = true;
  Vec3 bound_center{0, 0, 0};  // bounding sphere, world
  double bound_radius = 0;
};

struct Light {
  Vec3 position_in_world{0, 0, 0};
  double power = 1;  // irradiance ~ power / (d^2 + 1)
};

struct Hit {
  double t = 0;          // ray parameter (z-depth for camera rays with d.z = 1 in the camera)
  Vec3 normal{0, 0, 1};  // world, unit, facing the ray origin side
  Vec2 uv{0, 0};         // surface coordinates, metres
  int material = 0;
};

}  // namespace s2d::synth

namespace s2d {

struct SyntheticScene::Impl {
  SynthConfig config;
  int seed = 0;
  Eigen::Vector3d room{4, 4, 3};  // extent, metres
  std::vector<synth::Material> materials;
  int floor_material = 0, ceiling_material = 0;
  int wall_materials[4] = {0, 0, 0, 0};  // x = 0, x = max, y = 0, y = max
  std::vector<synth::Primitive> primitives;
  std::vector<synth::Light> lights;
  double ambient = 0.25;

  // Trajectory parameters (drawn in Generate).
  Eigen::Vector2d path_center{2, 2};
  Eigen::Vector2d path_axes{1, 1};  // ellipse semi-axes, metres
  double path_phase0 = 0, path_direction = 1;
  double camera_height = 1.4;
  double pitch0 = -0.25;  // radians, negative = looking down
  double yaw_offset = 0;  // radians, from the direction to the path centre
  struct Sine {
    double amplitude = 0, frequency_hz = 0, phase = 0;
  };
  std::vector<Sine> jitter[6];  // x y z (metres), yaw pitch roll (radians)
  Sine look_sweep;              // slow yaw sweep, radians
  Sine pitch_sweep;             // slow pitch sweep, radians
  Sine height_sweep;            // slow up/down, metres

  // Ray casting. `d` need not be unit; returns the hit with the smallest t in
  // (t_min, t_max). `candidates` (indices into primitives) or all when null.
  bool Intersect(const synth::Vec3& o, const synth::Vec3& d, double t_min, double t_max,
                 const std::vector<int>* candidates, synth::Hit* hit) const;
  // Any object between `point` and light `light` (excluding the end points)?
  bool Occluded(const synth::Vec3& point, int light) const;
  // Light buffers (Haines & Greenberg 1986): per light a cube map of directions,
  // each cell listing the objects whose bounding sphere it may see, so that a
  // shadow ray tests only a few objects. Built once per scene (lights are static).
  static constexpr int kLightCells = 24;                     // per cube face side
  std::vector<std::vector<std::vector<int>>> light_buffers;  // [light][cell] -> primitives
  void BuildLightBuffers();
  synth::Vec3 Shade(const synth::Vec3& point, const synth::Hit& hit) const;  // linear RGB
  double DistanceToSurfaces(const synth::Vec3& p) const;
  Eigen::Isometry3d PoseAt(double t) const;
};

namespace synth {
// Albedo of a material at surface coordinates uv (metres). Linear RGB.
Vec3 Albedo(const Material& m, const Vec2& uv);
// Distance from a world point to a primitive's surface (0 inside).
double DistanceToPrimitive(const Primitive& p, const Vec3& point_in_world);
// Fills the derived fields (inverse pose, bounding sphere).
void FinishPrimitive(Primitive* p);
}  // namespace synth

}  // namespace s2d
