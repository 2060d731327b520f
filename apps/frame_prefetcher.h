#pragma once
// Loads the frames of a sequence ahead of the VO on its own thread (decoding
// PNGs costs about a third of a VO step), a few at most. Part of the densemap
// pipeline's VO driving (apps only).
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>

#include "s2d/core/dataset.h"

namespace s2d::app {

// Frame() of the sequence is called under `sequence_mutex`, which the caller
// shares for its own reads.
class FramePrefetcher {
 public:
  FramePrefetcher(const RgbdSequence& sequence, size_t count, std::mutex& sequence_mutex)
      : sequence_(sequence), count_(count), sequence_mutex_(sequence_mutex),
        thread_([this] { Run(); }) {}
  ~FramePrefetcher() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    changed_.notify_all();
    thread_.join();
  }
  // The next frame in order; rethrows a loading error (naming the file).
  RgbdFrame Next() {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return !frames_.empty() || error_; });
    if (frames_.empty()) std::rethrow_exception(error_);
    RgbdFrame f = std::move(frames_.front());
    frames_.pop_front();
    changed_.notify_all();
    return f;
  }

 private:
  void Run() {
    for (size_t i = 0; i < count_; ++i) {
      {
        std::unique_lock<std::mutex> lock(mutex_);
        changed_.wait(lock, [&] { return frames_.size() < kAhead || stop_; });
        if (stop_) return;
      }
      RgbdFrame f;
      try {
        std::lock_guard<std::mutex> lock(sequence_mutex_);
        f = sequence_.Frame(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        error_ = std::current_exception();
        changed_.notify_all();
        return;
      }
      std::lock_guard<std::mutex> lock(mutex_);
      frames_.push_back(std::move(f));
      changed_.notify_all();
    }
  }
  static constexpr size_t kAhead = 4;
  const RgbdSequence& sequence_;
  size_t count_;
  std::mutex& sequence_mutex_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<RgbdFrame> frames_;
  std::exception_ptr error_;
  bool stop_ = false;
  std::thread thread_;  // last: starts after the members above exist
};

}  // namespace s2d::app
