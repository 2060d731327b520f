#include "testing/testing.h"

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <random>
#include <vector>

namespace s2d::testing {
namespace {

// Removes the temporary directories of a test once it has passed, and of a
// suite (made in SetUpTestSuite) once the whole suite has passed. A failure
// keeps them, and says where, for a look at what the test wrote.
class TempDirCleaner : public ::testing::EmptyTestEventListener {
 public:
  void Add(const std::string& dir, bool suite_level) {
    (suite_level ? suite_dirs_ : test_dirs_).push_back(dir);
  }
  void OnTestEnd(const ::testing::TestInfo& info) override {
    Clean(&test_dirs_, !info.result()->Failed());
  }
  void OnTestSuiteEnd(const ::testing::TestSuite& suite) override {
    Clean(&suite_dirs_, !suite.Failed());
  }

 private:
  static void Clean(std::vector<std::string>* dirs, bool passed) {
    for (const std::string& dir : *dirs) {
      std::error_code ignored;
      if (passed)
        std::filesystem::remove_all(dir, ignored);
      else
        std::fprintf(stderr, "kept the failed test's files in %s\n", dir.c_str());
    }
    dirs->clear();
  }
  std::vector<std::string> test_dirs_, suite_dirs_;
};

TempDirCleaner& Cleaner() {
  // gtest owns (and deletes) a listener once appended.
  static TempDirCleaner* cleaner = [] {
    auto* c = new TempDirCleaner;
    ::testing::UnitTest::GetInstance()->listeners().Append(c);
    return c;
  }();
  return *cleaner;
}

}  // namespace

std::string SharedDataDir() { return S2D_SHARED_DATA_DIR; }
std::string SharedData(const std::string& relative) {
  return (std::filesystem::path(S2D_SHARED_DATA_DIR) / relative).string();
}
std::string SourceDir() { return S2D_SOURCE_DIR; }

std::string MakeTempDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const auto* suite = ::testing::UnitTest::GetInstance()->current_test_suite();
  std::string name = info    ? std::string(info->test_suite_name()) + "_" + info->name()
                     : suite ? std::string(suite->name())
                             : "s2d";
  std::random_device rd;
  const auto dir = std::filesystem::temp_directory_path() /
                   ("s2d_test_" + name + "_" + std::to_string(rd()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  Cleaner().Add(dir.string(), /*suite_level=*/info == nullptr);
  return dir.string();
}

int RunShell(const std::string& command, std::string* output) {
  output->clear();
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return -1;
  std::array<char, 4096> buffer;
  while (fgets(buffer.data(), static_cast<int>(buffer.size()), pipe)) *output += buffer.data();
  return pclose(pipe);
}

}  // namespace s2d::testing
