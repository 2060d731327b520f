#include "config_registry.h"

#include <filesystem>
#include <functional>
#include <utility>
#include <vector>

#include "s2d/densify/training.h"
#include "s2d/core/synthetic.h"
#include "s2d/vo/visual_odometry.h"
#include "s2d/densify/depth_predictor.h"
#include "densemap_pipeline.h"
#include "s2d/mapping/dense_map.h"
#include "yaml_config.h"

namespace s2d::app {

namespace {
template <class Config>
std::string Load(const std::string& path) {
  Config config;
  LoadYamlConfig(path, config);
  return ConfigToYaml(config);
}

struct Entry {
  const char* prefix;  // file name starts with this
  std::function<std::string(const std::string&)> load;
};

const std::vector<Entry>& Registry() {
  // Each module's config struct registers its file-name prefix here.
  static const std::vector<Entry> entries = {
      {"train", Load<TrainConfig>},
      {"synth", Load<SynthConfig>},
      {"vo", Load<VoConfig>},
      {"mapping", Load<MappingConfig>},
      {"densemap", Load<DensemapConfig>},
      {"densify", Load<DepthPredictorOptions>},
  };
  return entries;
}
}  // namespace

std::string LoadConfigFileByName(const std::string& path) {
  const std::string name = std::filesystem::path(path).filename().string();
  for (const Entry& e : Registry()) {
    if (name.rfind(e.prefix, 0) == 0) return e.load(path);
  }
  throw Error(path + ": no config struct is registered for this file name "
                     "(apps/config_registry.cc)");
}

}  // namespace s2d::app
