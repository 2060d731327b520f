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
    // A RunOutputs staging folder (symlinks are not followed).
    else if (entry.is_directory(ec) && !entry.is_symlink(ec) && fs::remove_all(entry.path(), ec) > 0)
      ++removed;
  }
  return removed;
}

namespace {
// A name from a manifest or an owned list: relative, without "..", so that
// an edited manifest cannot make Commit remove files outside the folder.
bool IsSafeRelative(const std::string& name) {
  const fs::path p(name);
  if (name.empty() || p.is_absolute()) return false;
  for (const auto& part : p)
    if (part == "..") return false;
  return true;
}

// Removes the empty folders from `leaf` up to (not including) `root`.
void PruneEmptyParents(const fs::path& root, fs::path leaf) {
  std::error_code ec;
  while (!leaf.empty() && leaf != root && fs::is_directory(leaf, ec) && fs::is_empty(leaf, ec)) {
    fs::remove(leaf, ec);
    leaf = leaf.parent_path();
  }
}
}  // namespace

RunOutputs::RunOutputs(const std::string& dir, std::vector<std::string> owned, std::string manifest)
    : dir_(dir.empty() ? "." : dir), manifest_(std::move(manifest)), owned_(std::move(owned)) {
  static std::atomic<int> counter{0};
  for (const std::string& name : owned_)
    Require(IsSafeRelative(name), "RunOutputs: owned name '" + name + "' must be relative");
  MakeDirectories(dir_);
  RemoveStaleTempFiles(dir_);
  // Temporary files that writers killed before RunOutputs existed left in a folder of the run.
  for (const std::string& name : owned_)
    if (!name.empty() && name.back() == '/' && IsDirectory(JoinPath(dir_, name)))
      RemoveStaleTempFiles(JoinPath(dir_, name));
  const std::string label = manifest_.empty() ? "s2d_run" : fs::path(manifest_).stem().string();
  staging_ = JoinPath(dir_, "." + label + ".tmp" + std::to_string(getpid()) + "_" +
                                std::to_string(counter++));
  std::error_code ec;
  fs::create_directory(staging_, ec);
  if (ec) ThrowFileError(staging_, "cannot create the staging folder of the outputs: " + ec.message());
}

RunOutputs::~RunOutputs() {
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

std::string RunOutputs::Path(const std::string& name) const {
  Require(IsSafeRelative(name), "RunOutputs: output name '" + name + "' must be relative");
  const fs::path p = fs::path(staging_) / name;
  MakeDirectories(p.parent_path().string());
  return p.string();
}

std::string RunOutputs::FinalPath(const std::string& name) const { return JoinPath(dir_, name); }

std::vector<std::string> RunOutputs::Commit() {
  Require(!committed_, "RunOutputs::Commit called twice for " + dir_);
  committed_ = true;
  const fs::path root(dir_);
  std::error_code ec;
  std::vector<std::string> stale;
  if (!manifest_.empty()) {
    const fs::path manifest = root / manifest_;
    if (fs::is_regular_file(manifest, ec)) {
      std::istringstream lines(ReadTextFile(manifest.string()));
      for (std::string line; std::getline(lines, line);)
        if (!line.empty() && line[0] != '#' && IsSafeRelative(line)) stale.push_back(line);
      // First: from here until the new manifest, the folder holds no complete run.
      if (!fs::remove(manifest, ec) && ec)
        ThrowFileError(manifest.string(), "cannot remove the previous run's manifest: " + ec.message());
    }
  }
  for (const std::string& name : stale) {
    const fs::path p = root / name;
    if (fs::is_regular_file(fs::symlink_status(p, ec))) fs::remove(p, ec);
    PruneEmptyParents(root, p.parent_path());
  }
  for (const std::string& name : owned_) {
    const fs::path p = root / name;
    if (name.back() == '/') {
      fs::remove_all(p, ec);
    } else if (!fs::is_directory(fs::symlink_status(p, ec))) {
      fs::remove(p, ec);
    }
    if (ec) ThrowFileError(p.string(), "cannot remove the previous run's output: " + ec.message());
  }
  std::vector<std::string> written;
  for (auto it = fs::recursive_directory_iterator(staging_, ec); !ec && it != fs::end(it);
       it.increment(ec)) {
    if (it->is_regular_file()) written.push_back(fs::relative(it->path(), staging_).string());
  }
  if (ec) ThrowFileError(staging_, "cannot list the staged outputs: " + ec.message());
  std::sort(written.begin(), written.end());
  for (const std::string& name : written) {
    const fs::path target = root / name;
    MakeDirectories(target.parent_path().string());
    fs::rename(fs::path(staging_) / name, target, ec);
    if (ec) ThrowFileError(target.string(), "cannot move the output into place: " + ec.message());
  }
  if (!manifest_.empty()) {
    std::string text =
        "# s2d: the files of one complete run, written after all of them (a folder without "
        "this file holds an interrupted run's files)\n";
    for (const std::string& name : written) text += name + "\n";
    AtomicWriteText((root / manifest_).string(), text);
  }
  fs::remove_all(staging_, ec);
  return written;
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
