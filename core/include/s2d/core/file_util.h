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
// longer runs, and RunOutputs staging folders of the same form; returns how many.
int RemoveStaleTempFiles(const std::string& dir);

// The files of one run, written into `dir` as one unit: a kill at any moment
// leaves the previous run's files, or this run's, or part of this run's, but
// never files of two runs side by side (each file alone being atomic is not
// enough: a kill between two of them mixes runs).
//
//   RunOutputs out(dir, {"map.ply", "report.md", "keyframes/"});
//   WritePly(out.Path("map.ply"), ...);   // into a staging folder inside dir
//   ...
//   out.Commit();                          // the old run's files out, the new in, manifest last
//
// Commit removes the manifest first (the folder then holds no complete run),
// then the files the old manifest lists and every `owned` name (so a run from
// before manifests, or one that wrote files this run does not, leaves nothing
// stale), moves the staged files in and writes the manifest (their names) last.
// Staging inside `dir` keeps the renames on one file system, and files in `dir`
// that are not a run's output (the default sequence of `s2d densemap`) are left
// alone. A staging folder of a killed run is removed by the next one.
class RunOutputs {
 public:
  // owned: names relative to dir that this kind of run writes; "name/" is a
  // folder of the run's own, replaced whole. manifest: the file written last
  // ("" = none: then only the owned names are replaced). Creates dir and the
  // staging folder, so an unwritable dir fails here, before any work; throws
  // s2d::Error naming the path.
  RunOutputs(const std::string& dir, std::vector<std::string> owned,
             std::string manifest = "manifest.txt");
  // Without Commit (an error, an empty map): removes the staging folder; the
  // previous run's files stay as they were.
  ~RunOutputs();
  RunOutputs(const RunOutputs&) = delete;
  RunOutputs& operator=(const RunOutputs&) = delete;

  // Where to write `name` (relative to dir) now: inside the staging folder,
  // its parent folders made.
  std::string Path(const std::string& name) const;
  // Where `name` will be after Commit.
  std::string FinalPath(const std::string& name) const;
  const std::string& dir() const { return dir_; }
  const std::string& staging_dir() const { return staging_; }
  // Replaces the previous run's files by everything written under
  // staging_dir(); returns the names (relative to dir), sorted. Once only.
  std::vector<std::string> Commit();

 private:
  std::string dir_, staging_, manifest_;
  std::vector<std::string> owned_;
  bool committed_ = false;
};

std::string ReadTextFile(const std::string& path);  // throws naming the path
bool FileExists(const std::string& path);
bool IsDirectory(const std::string& path);
void MakeDirectories(const std::string& path);  // throws on failure
// File names (not paths) in `dir`, sorted.
std::vector<std::string> ListDirectory(const std::string& dir);
std::string JoinPath(const std::string& a, const std::string& b);

}  // namespace s2d
