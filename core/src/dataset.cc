// Placeholder: the dataset readers land here (issue 2, section 3).
#include "s2d/core/dataset.h"
#include "s2d/core/error.h"

namespace s2d {
std::string DetectSequenceFormat(const std::string& path) {
  throw Error(path + ": dataset readers are not built yet");
}
std::unique_ptr<RgbdSequence> OpenSequence(const std::string& path, const SequenceOptions&) {
  throw Error(path + ": dataset readers are not built yet");
}
}  // namespace s2d
