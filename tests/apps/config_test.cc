#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "config_registry.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/densify/model_file.h"
#include "s2d/densify/training.h"
#include "yaml_config.h"
#include "testing/testing.h"

namespace s2d::app {
namespace {

// Every file in configs/ must load with the struct it belongs to (docs/architecture.md).
TEST(Configs, EveryFileInConfigsLoads) {
  int loaded = 0;
  for (const auto& entry :
       std::filesystem::recursive_directory_iterator(testing::SourceDir() + "/configs")) {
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
       std::filesystem::recursive_directory_iterator(testing::SourceDir() + "/configs")) {
    const std::string name = entry.path().filename().string();
    if (entry.path().extension() != ".yaml" || name.rfind("train", 0) != 0) continue;
    TrainConfig config;
    LoadYamlConfig(entry.path().string(), config);
    if (config.init_weights.empty()) continue;
    EXPECT_TRUE(FileExists(testing::SourceDir() + "/" + config.init_weights))
        << name << ": init_weights " << config.init_weights;
    ++checked;
  }
  EXPECT_GE(checked, 2);  // train_nyu_finetune, train_shipped, ...
}

// The docs name configs by path; a renamed or moved config must not leave a
// dead path behind in them.
TEST(Configs, EveryConfigPathNamedInTheDocsExists) {
  const std::string root = testing::SourceDir();
  std::vector<std::string> docs = {"README.md", "models/README.md", "scripts/demo.sh",
                                   "scripts/test.sh"};
  for (const std::string dir : {"docs", "docs/results", "configs", "configs/experiments", "apps"}) {
    for (const auto& entry : std::filesystem::directory_iterator(root + "/" + dir)) {
      if (entry.is_regular_file()) docs.push_back(dir + "/" + entry.path().filename().string());
    }
  }
  const std::regex config_path(R"(configs/[A-Za-z0-9_/]+\.yaml)");
  int found = 0;
  for (const std::string& doc : docs) {
    const std::string text = ReadTextFile(root + "/" + doc);
    for (auto it = std::sregex_iterator(text.begin(), text.end(), config_path);
         it != std::sregex_iterator(); ++it) {
      EXPECT_TRUE(FileExists(root + "/" + it->str())) << doc << " names " << it->str();
      ++found;
    }
  }
  EXPECT_GT(found, 5);
}

// The shipped model's recipe must say the shipped model's architecture: the
// file that claims to have produced it cannot drift from it.
TEST(Configs, ShippedRecipeHasTheShippedModelsArchitecture) {
  TrainConfig recipe;
  LoadYamlConfig(testing::SourceDir() + "/configs/train_shipped.yaml", recipe);
  const ModelFile shipped =
      ReadModelFile(testing::SourceDir() + "/models/s2d_rgbd_r18_upproj_synth.s2dm");
  EXPECT_EQ(ConfigToYaml(recipe.model), ConfigToYaml(shipped.spec));
}

// `extends:` applies the base first (its path relative to the extending file),
// then the file's own keys; nested maps merge key by key.
TEST(Configs, ExtendsAppliesTheBaseThenOverridesKeyByKey) {
  const std::string dir = testing::MakeTempDir();
  std::filesystem::create_directories(dir + "/sub");
  std::ofstream(dir + "/base.yaml") << "model:\n  modality: rgbd\n  decoder_skips: true\n"
                                       "learning_rate: 0.01\nbatch_size: 4\n";
  std::ofstream(dir + "/sub/mid.yaml") << "extends: ../base.yaml\nbatch_size: 6\n";
  std::ofstream(dir + "/sub/child.yaml")
      << "extends: mid.yaml\nmodel:\n  modality: rgb\nlearning_rate: 0.002\n";
  TrainConfig config;
  LoadYamlConfig(dir + "/sub/child.yaml", config);
  EXPECT_EQ(config.model.modality, "rgb");        // the child's
  EXPECT_TRUE(config.model.decoder_skips);        // the base's, beside the child's model key
  EXPECT_EQ(config.learning_rate, 0.002);         // the child's over the base's
  EXPECT_EQ(config.batch_size, 6);                // the middle file's over the base's
  EXPECT_EQ(ConfigToYaml(config).find("extends"), std::string::npos);  // printed flat

  // An error in a base names the base file.
  std::ofstream(dir + "/bad_base.yaml") << "learning_rte: 0.01\n";
  std::ofstream(dir + "/bad_child.yaml") << "extends: bad_base.yaml\n";
  try {
    TrainConfig c;
    LoadYamlConfig(dir + "/bad_child.yaml", c);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad_base.yaml: unknown key 'learning_rte'"),
              std::string::npos) << e.what();
  }
  // A missing base and a cycle are errors, not a crash.
  std::ofstream(dir + "/orphan.yaml") << "extends: nowhere.yaml\n";
  EXPECT_THROW({ TrainConfig c; LoadYamlConfig(dir + "/orphan.yaml", c); }, Error);
  std::ofstream(dir + "/loop.yaml") << "extends: loop.yaml\n";
  try {
    TrainConfig c;
    LoadYamlConfig(dir + "/loop.yaml", c);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("extends"), std::string::npos) << e.what();
  }
  // `extends` is a top-level key only.
  std::ofstream(dir + "/nested.yaml") << "model:\n  extends: base.yaml\n";
  EXPECT_THROW({ TrainConfig c; LoadYamlConfig(dir + "/nested.yaml", c); }, Error);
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
