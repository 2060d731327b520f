#pragma once
// Where the `s2d` commands find model files, the shipped one included.
#include <string>

namespace s2d::app {

// The shipped RGBd model (models/README.md), relative to a data root below.
inline constexpr const char* kShippedModel = "models/s2d_rgbd_r18_upproj_synth.s2dm";

// A model path as given if it exists or is absolute; else the first existing
// of <exe>/../share/s2d/<path> (an installed s2d) and <source tree>/<path> (a
// build tree); else unchanged, so that the reader's error names it.
std::string ResolveModelPath(const std::string& path);

}  // namespace s2d::app
