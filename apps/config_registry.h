#pragma once
// Which config struct each file in configs/ holds, so that a test can load all
// of them (docs/architecture.md: every file in configs/ loads in a test).
#include <string>

namespace s2d::app {

// Loads `path` with the struct its file name selects (vo*.yaml -> VoConfig,
// synth*.yaml -> SynthConfig, ...) and returns the effective config as YAML.
// Throws s2d::Error for a file name no struct claims, or a bad file.
std::string LoadConfigFileByName(const std::string& path);

}  // namespace s2d::app
