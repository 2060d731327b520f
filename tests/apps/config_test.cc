#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "config_registry.h"
#include "s2d/core/error.h"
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

}  // namespace
}  // namespace s2d::app
