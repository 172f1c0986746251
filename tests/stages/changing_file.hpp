#pragma once
// A file that is replaced between two reads, for the tests of cache keys: a named pipe that serves contents[i] to
// its i-th opener. A stage that hashes one read and parses another then keys one content under the other's hash.
#include <fcntl.h>
#include <sys/inotify.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace funco::test {

class ChangingFile {
 public:
  ChangingFile(std::filesystem::path path, std::vector<std::string> contents) : path_(std::move(path)) {
    std::signal(SIGPIPE, SIG_IGN);  // a reader that stops early must not end the test
    if (::mkfifo(path_.c_str(), 0644) != 0) throw std::runtime_error(path_.string() + ": mkfifo failed");
    // A reader sees the end of a content only while no writer has the pipe open: the next content waits until the
    // reader has closed it (inotify's IN_CLOSE_NOWRITE).
    closes_ = ::inotify_init1(IN_CLOEXEC);
    if (closes_ < 0 || ::inotify_add_watch(closes_, path_.c_str(), IN_CLOSE_NOWRITE) < 0)
      throw std::runtime_error(path_.string() + ": inotify failed");
    writer_ = std::thread([this, contents = std::move(contents)] {
      for (const auto& c : contents) {
        const int fd = ::open(path_.c_str(), O_WRONLY);  // waits for the next reader
        if (fd < 0 || stop_) {
          if (fd >= 0) ::close(fd);
          return;
        }
        for (size_t done = 0; done < c.size();) {
          const ssize_t w = ::write(fd, c.data() + done, c.size() - done);
          if (w <= 0) break;
          done += size_t(w);
        }
        ::close(fd);
        char events[4096];
        if (::read(closes_, events, sizeof events) <= 0) return;  // the reader closed it
        ++served_;
      }
    });
  }
  ~ChangingFile() {
    stop_ = true;
    const int fd = ::open(path_.c_str(), O_RDONLY | O_NONBLOCK);  // releases a writer waiting for a reader
    writer_.join();
    if (fd >= 0) ::close(fd);
    ::close(closes_);
    std::filesystem::remove(path_);
  }
  ChangingFile(const ChangingFile&) = delete;
  ChangingFile& operator=(const ChangingFile&) = delete;

  int reads() const { return served_; }  // contents read (and closed) so far

 private:
  std::filesystem::path path_;
  std::atomic<bool> stop_{false};
  std::atomic<int> served_{0};
  int closes_ = -1;
  std::thread writer_;
};

}  // namespace funco::test
