#include "pipeline/core/progress.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>

namespace funco {

static bool stderr_is_interactive() {
  const char* ci = std::getenv("CI");
  return ::isatty(2) && !(ci && *ci);
}

Progress::Progress(std::string label, size_t total)
    : label_(std::move(label)), total_(total), start_(std::chrono::steady_clock::now()), tty_(stderr_is_interactive()) {}

Progress::~Progress() { finish(); }

void Progress::tick(size_t n) {
  size_t done = done_.fetch_add(n) + n;
  auto now = std::chrono::steady_clock::now();
  std::lock_guard lock(mu_);
  if (tty_) {
    if (now - last_draw_ < std::chrono::milliseconds(100) && done < total_) return;
    last_draw_ = now;
    draw(done, false);
  } else if (total_ > 0) {
    size_t decile = done * 10 / total_;
    if (decile > last_decile_ && done < total_) {
      last_decile_ = decile;
      draw(done, false);
    }
  }
}

void Progress::resume(size_t n) {
  {
    std::lock_guard lock(mu_);
    resumed_ += n;
  }
  tick(n);
}

void Progress::finish() {
  std::lock_guard lock(mu_);
  if (finished_) return;
  finished_ = true;
  draw(done_.load(), true);
}

static std::string clock_str(double s) {
  if (!(s >= 0) || s > 1e7) return "--:--";
  int t = int(s + 0.5);
  char buf[32];
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%d:%02d:%02d", t / 3600, t / 60 % 60, t % 60);
  else std::snprintf(buf, sizeof buf, "%d:%02d", t / 60, t % 60);
  return buf;
}

void Progress::draw(size_t done, bool final) {
  double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const size_t ran = done > resumed_ ? done - resumed_ : 0;
  double rate = elapsed > 0 ? ran / elapsed : 0;
  double eta = rate > 0 && total_ >= done ? (total_ - done) / rate : -1;
  if (tty_) {
    const int width = 30;
    int fill = total_ ? int(width * double(done) / total_) : width;
    std::string bar(fill, '#');
    bar.resize(width, ' ');
    std::fprintf(stderr, "\r%s [%s] %zu/%zu %.1f/s ETA %s%s", label_.c_str(), bar.c_str(), done, total_, rate,
                 clock_str(final ? 0 : eta).c_str(), final ? "\n" : "");
  } else {
    std::fprintf(stderr, "%s: %zu/%zu (%.1f/s, %s elapsed%s)\n", label_.c_str(), done, total_, rate,
                 clock_str(elapsed).c_str(), final ? "" : (", ETA " + clock_str(eta)).c_str());
  }
  std::fflush(stderr);
}

}  // namespace funco
