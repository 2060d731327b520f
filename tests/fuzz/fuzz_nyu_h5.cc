// NYU Depth v2 HDF5 files (authors' preprocessing layout).
#include <cmath>

#include "fuzz_util.h"
#include "s2d/core/dataset.h"
#include "s2d/core/file_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string dir = s2d::fuzz::ScratchDir() + "/h5";
  s2d::MakeDirectories(dir);
  s2d::fuzz::WriteInput(data, size, "h5/00001.h5");
  s2d::fuzz::Run([&] {
    const auto sequence = s2d::OpenSequence(dir);
    const s2d::RgbdFrame frame = sequence->Frame(0);
    for (int r = 0; r < frame.depth.rows; ++r) {
      for (int c = 0; c < frame.depth.cols; ++c) {
        const float d = frame.depth.at<float>(r, c);
        if (!std::isfinite(d) || d < 0 || d > 100) s2d::fuzz::Violation("h5: depth out of range");
      }
    }
  });
  return 0;
}
