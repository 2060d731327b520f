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

// DESIGN.md: every file in configs/ must load with the struct it belongs to.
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

}  // namespace
}  // namespace s2d::app
