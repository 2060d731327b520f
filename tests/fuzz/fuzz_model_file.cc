// s2d model files. The CRC-32 of format 2 stops nearly every mutation at the
// checksum, so each input is also parsed as format 1 (version set to 1, the
// trailer dropped): the parser behind the checksum gets fuzzed too.
#include <cstring>
#include <string>

#include "fuzz_util.h"
#include "s2d/densify/model_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using s2d::fuzz::Run;
  const std::string path = s2d::fuzz::WriteInput(data, size, "model.s2dm");
  Run([&] { s2d::ReadModelFile(path); });
  if (size >= 16) {
    std::string v1(reinterpret_cast<const char*>(data), size - 4);
    const uint32_t one = 1;
    std::memcpy(&v1[8], &one, 4);
    const std::string v1_path = s2d::fuzz::WriteInput(
        reinterpret_cast<const uint8_t*>(v1.data()), v1.size(), "model_v1.s2dm");
    Run([&] {
      const s2d::ModelFile file = s2d::ReadModelFile(v1_path);
      file.spec.Check();  // must hold for anything the reader returns
    });
  }
  return 0;
}
