#pragma once
// An exclusive lock on a run directory, so two processes never write one run's files (checkpoints, logs) in turn.
// flock(2) on DIR/.lock: the kernel drops it when the process ends, however it ends, so no stale lock remains.
#include <filesystem>

namespace funco {

class DirLock {
 public:
  // InputError naming the directory (and the holder's pid when it wrote one) when another process holds it.
  explicit DirLock(const std::filesystem::path& dir);
  ~DirLock();
  DirLock(const DirLock&) = delete;
  DirLock& operator=(const DirLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace funco
