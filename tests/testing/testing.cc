#include "testing/testing.h"

#include <filesystem>
#include <random>

#include <gtest/gtest.h>

namespace s2d::testing {

std::string SharedDataDir() { return S2D_SHARED_DATA_DIR; }
std::string SharedData(const std::string& relative) {
  return (std::filesystem::path(S2D_SHARED_DATA_DIR) / relative).string();
}
std::string SourceDir() { return S2D_SOURCE_DIR; }

std::string MakeTempDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "_" + info->name() : "s2d";
  std::random_device rd;
  const auto dir = std::filesystem::temp_directory_path() /
                   ("s2d_test_" + name + "_" + std::to_string(rd()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

}  // namespace s2d::testing
