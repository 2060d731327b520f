#pragma once
// Internal: constructors of the LibTorch backends, implemented in the .cc files
// that include torch (cnn_backend.cc, torchscript_backend.cc). The factory in
// depth_predictor.cc calls them.
#include <memory>

#include "s2d/densify/depth_predictor.h"

namespace s2d::internal {

std::unique_ptr<DepthPredictor> CreateCnnPredictor(const DepthPredictorOptions& options);
std::unique_ptr<DepthPredictor> CreateTorchScriptPredictor(const DepthPredictorOptions& options);

}  // namespace s2d::internal
