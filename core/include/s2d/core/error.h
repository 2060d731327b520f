#pragma once
// Errors for bad files, configs and models. Expected per-frame failures are
// reported as a status in a result struct instead (docs/architecture.md).
#include <stdexcept>
#include <string>

namespace s2d {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// "<path>: <problem>", or "<path>:<line>: <problem>" when line > 0.
[[noreturn]] void ThrowFileError(const std::string& path, const std::string& problem,
                                 int line = 0);

// Throws s2d::Error("<what>") unless `condition` holds.
inline void Require(bool condition, const std::string& what) {
  if (!condition) throw Error(what);
}

}  // namespace s2d
