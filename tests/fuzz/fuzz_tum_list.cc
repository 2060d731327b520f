// TUM RGB-D folder lists: the input serves as rgb.txt, depth.txt and
// groundtruth.txt of one folder, opened as a sequence.
#include "fuzz_util.h"
#include "s2d/core/dataset.h"
#include "s2d/core/file_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string dir = s2d::fuzz::ScratchDir() + "/tum";
  s2d::MakeDirectories(dir);
  for (const char* name : {"tum/rgb.txt", "tum/depth.txt", "tum/groundtruth.txt"}) {
    s2d::fuzz::WriteInput(data, size, name);
  }
  s2d::fuzz::Run([&] {
    const auto sequence = s2d::OpenSequence(dir);
    if (sequence->size() > 0) sequence->Frame(0);
  });
  return 0;
}
