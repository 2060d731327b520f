#include "s2d/core/error.h"

namespace s2d {

void ThrowFileError(const std::string& path, const std::string& problem, int line) {
  std::string where = path;
  if (line > 0) where += ":" + std::to_string(line);
  throw Error(where + ": " + problem);
}

}  // namespace s2d
