#pragma once
// Progress reporting for long work: a redrawn bar (items, rate, ETA) when stderr is a terminal,
// otherwise a plain log line at every 10 % so CI logs stay short. Thread-safe.
#include <atomic>
#include <chrono>
#include <cstddef>
#include <mutex>
#include <string>

namespace funco {

class Progress {
 public:
  Progress(std::string label, size_t total);
  ~Progress();
  void tick(size_t n = 1);
  // n items already done before this run (a resumed stage): shown as done, left out of the rate and the ETA.
  void resume(size_t n);
  void finish();

 private:
  void draw(size_t done, bool final);
  std::string label_;
  size_t total_;
  std::atomic<size_t> done_{0};
  size_t resumed_ = 0;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_{};
  size_t last_decile_ = 0;
  bool tty_;
  bool finished_ = false;
  std::mutex mu_;
};

}  // namespace funco
