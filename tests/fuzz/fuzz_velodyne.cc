// KITTI velodyne scans (float32 x y z r), projected with a fixed KITTI camera.
#include "fuzz_util.h"
#include "s2d/core/frame_readers.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = s2d::fuzz::WriteInput(data, size, "scan.bin");
  s2d::fuzz::Run([&] {
    const cv::Mat points = s2d::ReadVelodyneBin(path);
    s2d::KittiCalibration calib;
    calib.p2 << 721.5, 0, 609.6, 44.9, 0, 721.5, 172.9, 0.2, 0, 0, 1, 0.003;
    calib.velo_to_cam << 0, -1, 0, 0, 0, 0, -1, -0.08, 1, 0, 0, -0.27;
    const cv::Mat depth = s2d::ProjectLidarToCamera2(points, calib, {1242, 375});
    for (int r = 0; r < depth.rows; ++r) {
      for (int c = 0; c < depth.cols; ++c) {
        const float d = depth.at<float>(r, c);
        if (!(d >= 0) || !std::isfinite(d)) s2d::fuzz::Violation("velodyne: bad projected depth");
      }
    }
  });
  return 0;
}
