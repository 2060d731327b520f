// Format detection and dispatch to the readers in src/readers/ (one per layout).
#include "s2d/core/dataset.h"

#include <functional>
#include <vector>

#include "readers/readers.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"

namespace s2d {
namespace {

using Opener =
    std::function<std::unique_ptr<RgbdSequence>(const std::string&, const SequenceOptions&)>;
struct Layout {
  const char* format;
  bool (*probe)(const std::string&);
  Opener open;
};

// Probe order matters only for folders that match several layouts: explicit
// index files first, generic image pairs last.
const std::vector<Layout>& Layouts() {
  static const std::vector<Layout> layouts = {
      {"tum", readers::LooksLikeTum, readers::OpenTum},
      {"nyu_raw", readers::LooksLikeNyuRaw, readers::OpenNyuRaw},
      {"frame", readers::LooksLikeFrameLayout, readers::OpenFrameLayout},
      {"kitti", readers::LooksLikeKitti, readers::OpenKitti},
      {"color_depth", readers::LooksLikeColorDepth, readers::OpenColorDepth},
      {"nyu_h5", readers::LooksLikeNyuH5, readers::OpenNyuH5},
      {"images", readers::LooksLikeImagePairs, readers::OpenImagePairs},
  };
  return layouts;
}

std::string KnownFormats() {
  std::string s;
  for (const Layout& l : Layouts()) s += (s.empty() ? "" : ", ") + std::string(l.format);
  return s;
}

const Layout* Probe(const std::string& dir) {
  for (const Layout& l : Layouts()) {
    if (l.probe(dir)) return &l;
  }
  return nullptr;
}

// Finds the folder holding a known layout: `path` itself, or the single chain of
// sub-folders below it (nyu_h5 -> nyudepthv2/val/official). Several candidate
// sub-folders are an error listing them, not a silent choice.
std::string Resolve(const std::string& path, const Layout** layout) {
  if (!FileExists(path) && !IsDirectory(path)) ThrowFileError(path, "does not exist");
  if (!IsDirectory(path)) ThrowFileError(path, "is a file; give the dataset folder");
  std::string dir = path;
  for (int depth = 0; depth < 8; ++depth) {
    const std::vector<std::string> names = ListDirectory(dir);
    if (names.empty()) ThrowFileError(dir, "empty folder");
    *layout = Probe(dir);
    if (*layout) return dir;
    std::vector<std::string> subdirs;
    bool has_files = false;
    for (const std::string& n : names) {
      if (IsDirectory(JoinPath(dir, n))) {
        subdirs.push_back(n);
      } else if (!n.empty() && n[0] != '.') {
        has_files = true;
      }
    }
    if (subdirs.size() == 1 && !has_files) {
      dir = JoinPath(dir, subdirs[0]);
      continue;
    }
    if (subdirs.size() > 1) {
      std::string list;
      for (size_t i = 0; i < subdirs.size() && i < 8; ++i) list += (i ? ", " : "") + subdirs[i];
      if (subdirs.size() > 8) list += ", ...";
      ThrowFileError(dir, "unknown dataset layout; it has " + std::to_string(subdirs.size()) +
                              " sub-folders (" + list + "): give one of them");
    }
    break;
  }
  ThrowFileError(dir,
                 "unknown dataset layout (known: " + KnownFormats() + "; see docs/datasets.md)");
}

}  // namespace

std::string DetectSequenceFormat(const std::string& path) {
  const Layout* layout = nullptr;
  Resolve(path, &layout);
  return layout->format;
}

std::unique_ptr<RgbdSequence> OpenSequence(const std::string& path,
                                           const SequenceOptions& options) {
  if (!options.format.empty()) {
    for (const Layout& l : Layouts()) {
      if (options.format != l.format) continue;
      if (!IsDirectory(path)) ThrowFileError(path, "is not a folder");
      return l.open(path, options);
    }
    throw Error("unknown dataset format '" + options.format + "' (known: " + KnownFormats() + ")");
  }
  const Layout* layout = nullptr;
  const std::string dir = Resolve(path, &layout);
  return layout->open(dir, options);
}

}  // namespace s2d
