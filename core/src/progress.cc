#include "s2d/core/progress.h"

#include <cstdio>
#include <unistd.h>

namespace s2d {

namespace {
std::string FormatSeconds(double s) {
  char buf[32];
  const int total = static_cast<int>(s + 0.5);
  if (total >= 3600)
    std::snprintf(buf, sizeof(buf), "%dh%02dm", total / 3600, (total / 60) % 60);
  else
    std::snprintf(buf, sizeof(buf), "%dm%02ds", total / 60, total % 60);
  return buf;
}
}  // namespace

ProgressBar::ProgressBar(std::string label, size_t total)
    : label_(std::move(label)), total_(total), start_(std::chrono::steady_clock::now()),
      last_print_(start_), tty_(isatty(fileno(stderr))) {}

void ProgressBar::Update(size_t done, const std::string& extra) {
  done_ = done;
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double fraction = total_ ? static_cast<double>(done) / total_ : 1.0;
  const int decile = static_cast<int>(fraction * 10);
  if (tty_) {
    if (done < total_ && now - last_print_ < std::chrono::milliseconds(100)) return;
  } else if (decile == last_decile_ && done < total_) {
    return;
  }
  last_print_ = now;
  last_decile_ = decile;
  const double rate = elapsed > 0 ? done / elapsed : 0;
  const double eta = rate > 0 ? (total_ - done) / rate : 0;
  const int width = 30;
  const int filled = static_cast<int>(fraction * width);
  std::string bar(filled, '#');
  bar.resize(width, '.');
  std::fprintf(stderr, "%s%s [%s] %zu/%zu %.1f/s ETA %s %s%s", tty_ ? "\r" : "", label_.c_str(),
               bar.c_str(), done, total_, rate, FormatSeconds(eta).c_str(), extra.c_str(),
               tty_ ? "\033[K" : "\n");
  std::fflush(stderr);
}

void ProgressBar::Finish(const std::string& extra) {
  if (finished_) return;
  finished_ = true;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  // Items actually finished: a run stopped early (Ctrl-C) reports what it did.
  std::fprintf(stderr, "%s%s done: %zu/%zu in %s %s%s\n", tty_ ? "\r" : "", label_.c_str(), done_, total_,
               FormatSeconds(elapsed).c_str(), extra.c_str(), tty_ ? "\033[K" : "");
}

}  // namespace s2d
