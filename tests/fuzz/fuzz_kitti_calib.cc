// KITTI calib files (object benchmark calib/<n>.txt, odometry calib.txt).
#include "fuzz_util.h"
#include "s2d/core/frame_readers.h"
#include "s2d/core/limits.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = s2d::fuzz::WriteInput(data, size, "calib.txt");
  s2d::fuzz::Run([&] {
    const s2d::KittiCalibration calib = s2d::ReadKittiCalibration(path);
    if (!calib.p2.allFinite() || !calib.velo_to_cam.allFinite() || !calib.r0_rect.allFinite()) {
      s2d::fuzz::Violation("ReadKittiCalibration returned non-finite matrices");
    }
    s2d::CheckIntrinsics(s2d::KittiCamera2(calib, {1242, 375}), "P2");
  });
  return 0;
}
