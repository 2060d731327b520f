#pragma once
// Procedural indoor RGB-D sequences: the project's built-in data (no NYU or
// KITTI download is possible here). A seeded room (floor, walls, ceiling) with
// furniture-like boxes, cylinders and spheres, procedural textures defined in
// surface coordinates (so they are view-consistent), Lambertian shading with
// point lights, ray-cast analytically. World frame: z up, floor at z = 0, the
// room spans [0, size_x] x [0, size_y] x [0, height].
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "s2d/core/camera.h"
#include "s2d/core/config.h"
#include "s2d/core/pose.h"
#include "s2d/core/rgbd_frame.h"

namespace s2d {

struct SynthConfig {
  int seed = 1;          // scene + trajectory seed
  int num_frames = 300;  // frames in the written sequence
  double fps = 30;       // frame rate, Hz
  int width = 640;       // px; intrinsics: NYU colour camera rescaled to width x height
  int height = 480;      // px

  // Room.
  double room_size_min_m = 3.0;    // smallest room width/length, metres
  double room_size_max_m = 8.0;    // largest room width/length, metres
  double room_height_min_m = 2.5;  // metres
  double room_height_max_m = 3.2;  // metres
  int num_objects = 14;            // furniture placement attempts (tables, cabinets, ...)
  int num_pictures = 5;            // pictures / posters on the walls
  int max_lights = 3;              // 1..max_lights point lights under the ceiling
  bool shadows = true;             // cast shadow rays to the lights
  // Chance that each wall and the ceiling is plain paint (one flat colour, as
  // where ORB finds nothing on real walls). Drawn apart from the rest of the
  // room, so 0 gives every seed's room as before and any value keeps its layout.
  double plain_wall_chance = 0;

  // Camera (hand-held).
  double camera_speed_mps = 0.35;    // mean translation speed, m/s (less in small rooms)
  double camera_height_min_m = 1.1;  // metres above the floor
  double camera_height_max_m = 1.6;  // metres
  double position_jitter_m = 0.04;   // amplitude of the smooth hand shake, metres
  double rotation_jitter_deg = 3.0;  // amplitude of the smooth rotation shake, degrees
  double look_sweep_deg = 30.0;      // amplitude of the slow look-around (yaw), degrees
  double min_clearance_m = 0.5;      // camera centre to any surface, metres

  // Sensor effects (all off by default; --noise turns on a Kinect-like set).
  double depth_noise_std_m = 0;   // depth noise std at 1 m, metres; grows with z^2 (Kinect)
  bool depth_edge_holes = false;  // drop depth at depth discontinuities (Kinect shadows)
  double image_noise_std = 0;     // Gaussian colour noise std, 0..255 units
  double blur_sigma_px = 0;       // Gaussian blur of the colour image, pixels (0 = off)
  double max_depth_m = 0;         // depth beyond this becomes 0 (no return), metres; 0 = off

  int num_threads = 2;  // rendering threads

  template <class V>
  void VisitFields(V& v) {
    v("seed", seed);
    v("num_frames", num_frames);
    v("fps", fps);
    v("width", width);
    v("height", height);
    v("room_size_min_m", room_size_min_m);
    v("room_size_max_m", room_size_max_m);
    v("room_height_min_m", room_height_min_m);
    v("room_height_max_m", room_height_max_m);
    v("num_objects", num_objects);
    v("num_pictures", num_pictures);
    v("max_lights", max_lights);
    v("shadows", shadows);
    v("plain_wall_chance", plain_wall_chance);
    v("camera_speed_mps", camera_speed_mps);
    v("camera_height_min_m", camera_height_min_m);
    v("camera_height_max_m", camera_height_max_m);
    v("position_jitter_m", position_jitter_m);
    v("rotation_jitter_deg", rotation_jitter_deg);
    v("look_sweep_deg", look_sweep_deg);
    v("min_clearance_m", min_clearance_m);
    v("depth_noise_std_m", depth_noise_std_m);
    v("depth_edge_holes", depth_edge_holes);
    v("image_noise_std", image_noise_std);
    v("blur_sigma_px", blur_sigma_px);
    v("max_depth_m", max_depth_m);
    v("num_threads", num_threads);
  }
  void Check() const;  // throws s2d::Error "synth.<field> = <value>: <why>"

  // The camera of the rendered frames: NYU colour intrinsics (undistorted)
  // rescaled to width x height.
  PinholeCamera Camera() const;
  // Turns on a Kinect-like set of sensor effects (the `--noise` flag).
  void EnableSensorEffects();
};

class SyntheticScene {
 public:
  // Deterministic: the same (config, seed) gives the same room and trajectory.
  static SyntheticScene Generate(const SynthConfig& config, int seed);

  // Ray-traced frame from a pose: rgb CV_8UC3 (RGB order), depth CV_32F metres
  // (z-depth, 0 = none), camera, world_from_cam = pose, timestamp 0. No sensor
  // effects (see ApplySensorEffects). num_threads <= 0: the config's.
  RgbdFrame Render(const PinholeCamera& camera, const Eigen::Isometry3d& world_from_cam,
                   int num_threads = 0) const;
  // Distance along a unit ray to the first surface (for tests), nullopt if none.
  std::optional<double> CastRay(const Eigen::Vector3d& origin_in_world,
                                const Eigen::Vector3d& direction_in_world) const;
  // Distance from a point to the nearest surface (walls, floor, ceiling, objects).
  double DistanceToSurfaces(const Eigen::Vector3d& point_in_world) const;
  // A smooth hand-held camera trajectory inside this room looking at the
  // furniture: config.num_frames poses at config.fps (timestamps i / fps).
  // Every pose keeps min_clearance_m (of the generating config) from all surfaces.
  Trajectory MakeTrajectory(const SynthConfig& config) const;

  // Room extent: [0, x] x [0, y] x [0, z], metres.
  Eigen::Vector3d RoomSize() const;
  int NumPrimitives() const;  // objects, not counting the room
  int NumLights() const;

  struct Impl;
  const Impl* impl_for_testing() const { return impl_.get(); }

 private:
  std::shared_ptr<const Impl> impl_;
};

// Adds the config's sensor effects (depth noise, edge holes, image noise, blur,
// max range) to a rendered frame; deterministic given `seed`.
void ApplySensorEffects(const SynthConfig& config, uint64_t seed, RgbdFrame* frame);

struct SynthSummary {
  int frames = 0;
  double seconds = 0;  // wall time for rendering + writing
  double frames_per_second = 0;
  double min_depth_m = 0, max_depth_m = 0;  // over valid pixels of all frames
  double valid_depth_fraction = 0;          // valid pixels / all pixels
  Eigen::Vector3d room_size_m{0, 0, 0};     // the generated room
  int num_primitives = 0;                   // objects in it
  int num_lights = 0;
};

// Generates the scene (config.seed) and its trajectory and writes a TUM-layout
// folder: rgb/<t>.png, depth/<t>.png (16-bit, metres * 5000), rgb.txt,
// depth.txt, groundtruth.txt (TUM), intrinsics.txt (`fx fy cx cy width height`).
// Frames are rendered by config.num_threads workers; progress goes to stderr.
SynthSummary WriteSyntheticSequence(const SynthConfig& config, const std::string& out_dir);

}  // namespace s2d
