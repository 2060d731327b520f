#include "s2d/core/file_util.h"

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <cctype>
#include <cerrno>
#include <csignal>
#include <mutex>
#include <set>
#include <unistd.h>

#include "s2d/core/error.h"

namespace fs = std::filesystem;

namespace s2d {

namespace {

// "<stem>.tmp<pid>_<n><ext>" as AtomicWrite names its temporary files; the pid
// of the writer, or 0 when `name` is not one.
long TempFileWriter(const std::string& name) {
  const size_t at = name.rfind(".tmp");
  if (at == std::string::npos) return 0;
  size_t i = at + 4, digits = 0;
  long pid = 0;
  while (i < name.size() && std::isdigit(static_cast<unsigned char>(name[i])) && digits < 9) {
    pid = pid * 10 + (name[i++] - '0');
    ++digits;
  }
  if (digits == 0 || i >= name.size() || name[i] != '_') return 0;
  ++i;
  const size_t counter_start = i;
  while (i < name.size() && std::isdigit(static_cast<unsigned char>(name[i]))) ++i;
  if (i == counter_start || (i < name.size() && name[i] != '.')) return 0;
  return pid;
}

}  // namespace

int RemoveStaleTempFiles(const std::string& dir) {
  std::error_code ec;
  fs::directory_iterator it(dir.empty() ? "." : dir, ec);
  if (ec) return 0;
  int removed = 0;
  for (const auto& entry : it) {
    const long pid = TempFileWriter(entry.path().filename().string());
    if (pid <= 0 || pid == getpid()) continue;
    // The writer is gone (killed mid-write): nobody will rename this file.
    if (kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;
    if (entry.is_regular_file(ec) && fs::remove(entry.path(), ec)) ++removed;
  }
  return removed;
}

void AtomicWrite(const std::string& path, const std::function<void(const std::string&)>& write) {
  static std::atomic<int> counter{0};
  const fs::path target(path);
  {
    // Once per folder and process: a folder of many outputs is listed once.
    static std::mutex mutex;
    static std::set<std::string> cleaned;
    const std::string dir = target.parent_path().string();
    std::lock_guard<std::mutex> lock(mutex);
    if (cleaned.insert(dir).second) RemoveStaleTempFiles(dir);
  }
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
