// intrinsics.txt and 3x3 K files.
#include "fuzz_util.h"
#include "s2d/core/frame_readers.h"
#include "s2d/core/limits.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using s2d::fuzz::Run;
  const std::string path = s2d::fuzz::WriteInput(data, size, "intrinsics.txt");
  Run([&] {
    const s2d::PinholeCamera camera = s2d::ReadIntrinsicsFile(path);
    try {
      s2d::CheckIntrinsics(camera, "returned camera");
    } catch (const s2d::Error& e) {
      s2d::fuzz::Violation(std::string("ReadIntrinsicsFile accepted bad intrinsics: ") + e.what());
    }
  });
  Run([&] {
    const Eigen::Matrix3d k = s2d::ReadMatrix3x3File(path);
    if (!k.allFinite() || !(k(0, 0) > 0)) s2d::fuzz::Violation("ReadMatrix3x3File: bad K");
  });
  return 0;
}
