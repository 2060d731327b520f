// Colour and depth images (PNG, JPEG, PGM/PPM, BMP, TIFF...): every image reader.
#include <cmath>

#include "fuzz_util.h"
#include "s2d/core/frame_readers.h"
#include "s2d/core/image_io.h"
#include "s2d/core/limits.h"

namespace {

void CheckFrame(const cv::Mat& image, const char* reader) {
  try {
    s2d::CheckFrameSize(image.cols, image.rows, reader);
  } catch (const s2d::Error& e) {
    s2d::fuzz::Violation(std::string(reader) + " returned a frame outside the limits: " + e.what());
  }
}

void CheckDepth(const cv::Mat& depth, const char* reader) {
  CheckFrame(depth, reader);
  if (depth.type() != CV_32FC1) s2d::fuzz::Violation(std::string(reader) + ": not CV_32FC1");
  for (int r = 0; r < depth.rows; ++r) {
    const float* p = depth.ptr<float>(r);
    for (int c = 0; c < depth.cols; ++c) {
      if (!std::isfinite(p[c]) || p[c] < 0) s2d::fuzz::Violation(std::string(reader) + ": bad depth");
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using s2d::fuzz::Run;
  const std::string path = s2d::fuzz::WriteInput(data, size, "image");
  Run([&] {
    const cv::Mat rgb = s2d::ReadRgb(path);
    CheckFrame(rgb, "ReadRgb");
    if (rgb.type() != CV_8UC3) s2d::fuzz::Violation("ReadRgb: not CV_8UC3");
  });
  Run([&] { CheckDepth(s2d::ReadDepth16(path, 1000), "ReadDepth16"); });
  Run([&] { CheckDepth(s2d::ReadSunRgbdDepth(path), "ReadSunRgbdDepth"); });
  Run([&] { CheckFrame(s2d::ReadNetpbm(path), "ReadNetpbm"); });
  Run([&] { CheckFrame(s2d::ReadNetpbm(path, true), "ReadNetpbm"); });
  return 0;
}
