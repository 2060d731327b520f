#pragma once
#include <string>

namespace s2d::testing {

// ../shared/data beside the repository (real sample data, see its README).
std::string SharedDataDir();
std::string SharedData(const std::string& relative);
// The repository root (configs/, models/).
std::string SourceDir();
// A fresh empty directory under the system temp dir, unique to this test. It is
// removed when the test (or, made in SetUpTestSuite, the suite) passes, and
// kept, with its path printed, when it fails.
std::string MakeTempDir();
// Runs `command` in a shell; *output gets its stdout and stderr. Returns the
// exit status as pclose gives it (0 = success, -1 = could not start).
int RunShell(const std::string& command, std::string* output);

}  // namespace s2d::testing
