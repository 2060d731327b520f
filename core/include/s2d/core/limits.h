#pragma once
// Bounds on what enters from files and flags. A corrupt header or an absurd
// frame must fail with a message naming the file and the limit, before
// gigabytes are allocated or a network input is scaled out of all proportion.
#include <cstdint>
#include <string>

#include "s2d/core/camera.h"

namespace s2d {

// A frame under 16 px a side is no camera image but a wrong or corrupt file:
// the VO and the orb sampler find no feature in it (ORB's patch is 31 px), and
// a network would blow a few pixels up to its 304x228 input.
constexpr int kMinFrameSide = 16;                   // px, either side
constexpr int kMaxFrameSide = 16384;                // px, either side
constexpr int64_t kMaxFramePixels = int64_t(1) << 26;  // 67 Mpx (a 16-bit one is 134 MB)
constexpr double kMaxFrameAspect = 16;              // longer side / shorter side

// Throws s2d::Error "<what>: <w>x<h> frame ... (limit ...)" unless kMinFrameSide
// <= side <= kMaxFrameSide, pixels <= kMaxFramePixels and aspect <= kMaxFrameAspect.
void CheckFrameSize(int width, int height, const std::string& what);

// Thread counts from flags and configs: < 1 throws naming `what`; more than
// kMaxThreadsPerCore per hardware thread is capped with a warning.
constexpr int kMaxThreadsPerCore = 4;
int CapThreadCount(int requested, const std::string& what);

// Intrinsics as read from `source` (a file, a flag): fx, fy, cx, cy and the
// distortion finite; |fx|, |fy| in [1e-2, 1e7] px; fx > 0 (fy may be negative:
// ICL-NUIM's convention); when the size is known (width, height > 0) it passes
// CheckFrameSize and the principal point lies within one image size of the
// image. Throws s2d::Error "<source>: ..." naming the bad value.
void CheckIntrinsics(const PinholeCamera& camera, const std::string& source);

// A positive finite scale (e.g. depth units per metre) from `source`.
void CheckPositiveFinite(double value, const std::string& source, const std::string& name);

// "s2d: warning: <message>" on stderr.
void Warn(const std::string& message);

}  // namespace s2d
