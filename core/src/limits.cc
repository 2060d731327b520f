#include "s2d/core/limits.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <thread>

#include "s2d/core/error.h"

namespace s2d {

void CheckFrameSize(int width, int height, const std::string& what) {
  const std::string size = std::to_string(width) + "x" + std::to_string(height);
  if (width < 1 || height < 1) throw Error(what + ": " + size + " frame is empty");
  if (width > kMaxFrameSide || height > kMaxFrameSide) {
    throw Error(what + ": " + size + " frame is too large (limit " +
                std::to_string(kMaxFrameSide) + " px a side)");
  }
  if (int64_t(width) * height > kMaxFramePixels) {
    throw Error(what + ": " + size + " frame is too large (limit " +
                std::to_string(kMaxFramePixels) + " pixels)");
  }
  const double aspect = double(std::max(width, height)) / std::min(width, height);
  if (aspect > kMaxFrameAspect) {
    std::ostringstream s;
    s << what << ": " << size << " frame has aspect ratio " << aspect << " (limit "
      << kMaxFrameAspect << ": longer side / shorter side)";
    throw Error(s.str());
  }
  if (width < kMinFrameSide || height < kMinFrameSide) {
    throw Error(what + ": " + size + " frame is too small (minimum " +
                std::to_string(kMinFrameSide) + " px a side)");
  }
}

int CapThreadCount(int requested, const std::string& what) {
  if (requested < 1) throw Error(what + " = " + std::to_string(requested) + ": must be >= 1");
  const int cores = std::max(1u, std::thread::hardware_concurrency());
  const int cap = kMaxThreadsPerCore * cores;
  if (requested <= cap) return requested;
  Warn(what + " = " + std::to_string(requested) + " capped to " + std::to_string(cap) + " (" +
       std::to_string(kMaxThreadsPerCore) + " per hardware thread, " + std::to_string(cores) +
       " here)");
  return cap;
}

void CheckIntrinsics(const PinholeCamera& c, const std::string& source) {
  auto bad = [&](const char* field, double v, const char* why) {
    std::ostringstream s;
    s.precision(17);
    s << source << ": intrinsics " << field << " = " << v << ": " << why;
    throw Error(s.str());
  };
  const std::pair<const char*, double> values[] = {
      {"fx", c.fx()}, {"fy", c.fy()}, {"cx", c.cx()}, {"cy", c.cy()},
      {"k1", c.distortion().k1}, {"k2", c.distortion().k2}, {"p1", c.distortion().p1},
      {"p2", c.distortion().p2}, {"k3", c.distortion().k3}};
  for (const auto& [field, v] : values) {
    if (!std::isfinite(v)) bad(field, v, "must be finite");
  }
  if (!(c.fx() > 0)) bad("fx", c.fx(), "must be > 0");
  for (const auto& [field, v] : {std::make_pair("fx", c.fx()), std::make_pair("fy", c.fy())}) {
    if (!(std::abs(v) >= 1e-2 && std::abs(v) <= 1e7)) bad(field, v, "must be in 1e-2..1e7 px");
  }
  if (c.width() == 0 && c.height() == 0) return;  // size comes from the images
  CheckFrameSize(c.width(), c.height(), source + ": intrinsics size");
  if (!(c.cx() >= -c.width() && c.cx() <= 2.0 * c.width())) {
    bad("cx", c.cx(), ("must lie within one image width of the " + std::to_string(c.width()) +
                       "-px image")
                          .c_str());
  }
  if (!(c.cy() >= -c.height() && c.cy() <= 2.0 * c.height())) {
    bad("cy", c.cy(), ("must lie within one image height of the " + std::to_string(c.height()) +
                       "-px image")
                          .c_str());
  }
}

void CheckPositiveFinite(double value, const std::string& source, const std::string& name) {
  if (value > 0 && std::isfinite(value)) return;
  std::ostringstream s;
  s << source << ": " << name << " = " << value << ": must be finite and > 0";
  throw Error(s.str());
}

void Warn(const std::string& message) {
  std::fprintf(stderr, "s2d: warning: %s\n", message.c_str());
}

}  // namespace s2d
