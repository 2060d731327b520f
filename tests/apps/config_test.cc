#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "config_registry.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/densify/training.h"
#include "yaml_config.h"
#include "testing/testing.h"

namespace s2d::app {
namespace {

// Every file in configs/ must load with the struct it belongs to (docs/architecture.md).
TEST(Configs, EveryFileInConfigsLoads) {
  int loaded = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(testing::SourceDir() + "/configs")) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    EXPECT_NO_THROW(LoadConfigFileByName(entry.path().string()));
    ++loaded;
  }
  EXPECT_GT(loaded, 0);
}

// A fine-tuning config is only useful if its starting model ships with it.
TEST(Configs, InitWeightsOfTrainingConfigsAreInTheRepository) {
  int checked = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(testing::SourceDir() + "/configs")) {
    const std::string name = entry.path().filename().string();
    if (entry.path().extension() != ".yaml" || name.rfind("train", 0) != 0) continue;
    TrainConfig config;
    LoadYamlConfig(entry.path().string(), config);
    if (config.init_weights.empty()) continue;
    EXPECT_TRUE(FileExists(testing::SourceDir() + "/" + config.init_weights))
        << name << ": init_weights " << config.init_weights;
    ++checked;
  }
  EXPECT_GE(checked, 2);  // train_nyu_finetune, train_synth_finetune_l2, ...
}

// The effective config every command prints must be readable by a user and
// loadable as a config file that reproduces the run exactly.
TEST(Configs, EffectiveConfigPrintsShortNumbersAndLoadsBackUnchanged) {
  TrainConfig config;  // doubles and lists of doubles (rgb_mean) among its fields
  config.learning_rate = 0.004;
  config.weight_decay = 1e-4;
  const std::string yaml = ConfigToYaml(config);
  EXPECT_NE(yaml.find("learning_rate: 0.004\n"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("rgb_mean: [0.485, 0.456, 0.406]"), std::string::npos) << yaml;
  EXPECT_EQ(yaml.find("0000000"), std::string::npos) << yaml;

  const std::string path = testing::MakeTempDir() + "/effective.yaml";
  std::ofstream(path) << yaml;
  TrainConfig loaded;
  loaded.learning_rate = 1;  // must be overwritten by the file
  LoadYamlConfig(path, loaded);
  EXPECT_EQ(loaded.learning_rate, 0.004);
  EXPECT_EQ(loaded.weight_decay, 1e-4);
  EXPECT_EQ(loaded.model.rgb_std, config.model.rgb_std);
  EXPECT_EQ(ConfigToYaml(loaded), yaml);
  std::filesystem::remove_all(std::filesystem::path(path).parent_path());
}

}  // namespace
}  // namespace s2d::app
