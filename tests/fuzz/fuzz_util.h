#pragma once
// Shared by the fuzz harnesses: each gets the input as bytes, writes it where
// a reader expects a file, and calls the reader. An s2d::Error is the expected
// answer to bad input; anything else escaping (std::bad_alloc, cv::Exception,
// a crash) is a finding. After a successful read a harness checks what came
// back against the bounds the readers promise, so a plausible-looking wrong
// answer is a finding too.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "s2d/core/error.h"

namespace s2d::fuzz {

// A folder of this process (made once, under TMPDIR or /tmp).
inline const std::string& ScratchDir() {
  static const std::string dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/s2d_fuzz_XXXXXX";
    if (!mkdtemp(pattern.data())) std::abort();
    return pattern;
  }();
  return dir;
}

inline std::string WriteInput(const uint8_t* data, size_t size, const std::string& name) {
  const std::string path = ScratchDir() + "/" + name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
  out.close();
  if (!out) std::abort();
  return path;
}

// Runs `f`; an s2d::Error is a normal outcome.
template <class F>
void Run(F f) {
  try {
    f();
  } catch (const Error&) {
  }
}

// A violated promise: report and abort (libFuzzer and the replay both see it).
[[noreturn]] inline void Violation(const std::string& what) {
  std::fprintf(stderr, "s2d fuzz: %s\n", what.c_str());
  std::abort();
}

}  // namespace s2d::fuzz
