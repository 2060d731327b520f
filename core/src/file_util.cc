#include "s2d/core/file_util.h"

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "s2d/core/error.h"

namespace fs = std::filesystem;

namespace s2d {

void AtomicWrite(const std::string& path, const std::function<void(const std::string&)>& write) {
  static std::atomic<int> counter{0};
  const fs::path target(path);
  // Keep the extension last: some writers (cv::imwrite) pick the format from it.
  const std::string tmp =
      (target.parent_path() / (target.stem().string() + ".tmp" + std::to_string(getpid()) +
                               "_" + std::to_string(counter++) + target.extension().string()))
          .string();
  try {
    write(tmp);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp, ec);
    ThrowFileError(path, "cannot rename temporary file into place: " + ec.message());
  }
}

void AtomicWriteText(const std::string& path, const std::string& text) {
  AtomicWrite(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) ThrowFileError(tmp, "cannot open for writing");
    out << text;
    out.close();
    if (!out) ThrowFileError(tmp, "write failed");
  });
}

std::string ReadTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowFileError(path, "cannot open file");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

bool FileExists(const std::string& path) { return fs::is_regular_file(path); }
bool IsDirectory(const std::string& path) { return fs::is_directory(path); }

void MakeDirectories(const std::string& path) {
  std::error_code ec;
  fs::create_directories(path, ec);
  if (ec) ThrowFileError(path, "cannot create directory: " + ec.message());
}

std::vector<std::string> ListDirectory(const std::string& dir) {
  std::error_code ec;
  fs::directory_iterator it(dir, ec);
  if (ec) ThrowFileError(dir, "cannot list directory: " + ec.message());
  std::vector<std::string> names;
  for (const auto& entry : it) names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::string JoinPath(const std::string& a, const std::string& b) {
  return (fs::path(a) / b).string();
}

}  // namespace s2d
