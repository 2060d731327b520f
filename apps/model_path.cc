#include "model_path.h"

#include <filesystem>
#include <system_error>
#include <vector>

#include "s2d/core/file_util.h"

namespace s2d::app {

std::string ResolveModelPath(const std::string& path) {
  if (path.empty() || FileExists(path) || path.front() == '/') return path;
  std::vector<std::string> roots;
  // Relative to the running binary, so that an installed tree can be moved.
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) roots.push_back((exe.parent_path().parent_path() / "share" / "s2d").string());
  roots.push_back(S2D_SOURCE_DIR);
  for (const std::string& root : roots) {
    const std::string candidate = JoinPath(root, path);
    if (FileExists(candidate)) return candidate;
  }
  return path;
}

}  // namespace s2d::app
