// Placeholder until the CNN backend lands (issue 4).
#include "backends.h"
#include "s2d/core/error.h"

namespace s2d::internal {
std::unique_ptr<DepthPredictor> CreateCnnPredictor(const DepthPredictorOptions&) {
  throw Error("the cnn backend is not built yet");
}
std::unique_ptr<DepthPredictor> CreateTorchScriptPredictor(const DepthPredictorOptions&) {
  throw Error("the torchscript backend is not built yet");
}
}  // namespace s2d::internal
