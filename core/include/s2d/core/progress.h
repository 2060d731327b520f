#pragma once
// A single-line progress bar on stderr with rate and ETA; quiet when not a TTY
// except for a line every ~10 %.
#include <chrono>
#include <string>

namespace s2d {

class ProgressBar {
 public:
  ProgressBar(std::string label, size_t total);
  // Sets the number of finished items; `extra` is appended (e.g. "loss 0.12").
  void Update(size_t done, const std::string& extra = "");
  void Finish(const std::string& extra = "");

 private:
  std::string label_;
  size_t total_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_print_;
  size_t done_ = 0;  // last value given to Update, reported by Finish
  int last_decile_ = -1;
  bool tty_;
  bool finished_ = false;
};

}  // namespace s2d
