#pragma once
// Runs one `s2d` sub-command in-process, as the command line would, and
// returns what it printed on stdout (released on a throw, so the next test's
// capture still works).
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <gtest/gtest.h>

namespace s2d::testing {

// args: the sub-command and its arguments, e.g. {"densify", "--rgb", "a.png", ...}.
inline std::string RunCommand(void (*add_command)(CLI::App&), std::vector<std::string> args) {
  CLI::App app;
  add_command(app);
  args.insert(args.begin(), "s2d");
  std::vector<const char*> argv;
  for (const std::string& a : args) argv.push_back(a.c_str());
  ::testing::internal::CaptureStdout();
  try {
    app.parse(static_cast<int>(argv.size()), argv.data());
  } catch (...) {
    std::fflush(stdout);
    ::testing::internal::GetCapturedStdout();
    throw;
  }
  std::fflush(stdout);
  return ::testing::internal::GetCapturedStdout();
}

}  // namespace s2d::testing
