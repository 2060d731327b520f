// Pose files: TUM trajectories ("t tx ty tz qx qy qz qw") and 4x4 matrices.
#include "fuzz_util.h"
#include "s2d/core/pose.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using s2d::fuzz::Run;
  const std::string path = s2d::fuzz::WriteInput(data, size, "pose.txt");
  Run([&] { s2d::ReadTumTrajectory(path); });
  Run([&] { s2d::ReadMatrix4x4File(path); });
  return 0;
}
