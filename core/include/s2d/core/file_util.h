#pragma once
#include <functional>
#include <string>
#include <vector>

namespace s2d {

// Writes `path` safely: `write` gets a temporary path next to it; when it returns
// without throwing, the temporary file is renamed onto `path`, otherwise removed.
// An interrupted run therefore never leaves a half-written `path`. Before its
// first write into a folder, a process removes the temporary files there that
// a killed writer left behind (RemoveStaleTempFiles).
void AtomicWrite(const std::string& path, const std::function<void(const std::string&)>& write);
void AtomicWriteText(const std::string& path, const std::string& text);

// Removes "<stem>.tmp<pid>_<n><ext>" files in `dir` whose writer process no
// longer runs; returns how many.
int RemoveStaleTempFiles(const std::string& dir);

std::string ReadTextFile(const std::string& path);  // throws naming the path
bool FileExists(const std::string& path);
bool IsDirectory(const std::string& path);
void MakeDirectories(const std::string& path);  // throws on failure
// File names (not paths) in `dir`, sorted.
std::vector<std::string> ListDirectory(const std::string& dir);
std::string JoinPath(const std::string& a, const std::string& b);

}  // namespace s2d
