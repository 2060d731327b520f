#pragma once
// keyframes.txt, the keyframes `s2d vo -o` writes: per keyframe its pose and
// the landmarks it observes (pixel and world point). Text, one keyframe a block:
//   KF <frame_index> <timestamp> tx ty tz qx qy qz qw <n>   (world_from_cam)
//   then n lines: <landmark_id> <u> <v> <x> <y> <z>       (raw pixel; metres)
// Lines starting with '#' are comments. `s2d train` reads it back to train on
// the VO's own landmarks (TrainConfig::landmark_samples).
#include <string>
#include <vector>

#include "s2d/vo/visual_odometry.h"

namespace s2d {

// Atomic (temporary file, then rename).
void WriteKeyframesFile(const std::string& path, const std::vector<Keyframe>& keyframes);
// The keyframes without images (rgb empty; pixel_sigma 1). Throws s2d::Error
// naming the file and line for a malformed one.
std::vector<Keyframe> ReadKeyframesFile(const std::string& path);

}  // namespace s2d
