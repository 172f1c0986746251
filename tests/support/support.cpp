#include "tests/support/support.hpp"

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>

#include "pipeline/core/paths.hpp"

namespace funco::test {

std::filesystem::path data_dir() {
  static const std::filesystem::path dir = [] {
    auto d = find_data_dir();
    return std::filesystem::is_directory(d) ? d : std::filesystem::path();
  }();
  return dir;
}

int run_shell(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : 128;
}

std::string mpirun_2() {
  static const bool have = run_shell("command -v mpirun >/dev/null 2>&1") == 0;
  return have ? "mpirun --oversubscribe --allow-run-as-root -np 2 " : "";
}

AddressSpaceLimit::AddressSpaceLimit(size_t headroom) {
  struct rlimit lim {};
  if (getrlimit(RLIMIT_AS, &lim) != 0) throw std::runtime_error("getrlimit(RLIMIT_AS) failed");
  old_soft_ = lim.rlim_cur;
  unsigned long long pages = 0;
  std::ifstream("/proc/self/statm") >> pages;  // the first field: total mapped pages
  if (pages == 0) throw std::runtime_error("cannot read /proc/self/statm");
  rlim_t want = rlim_t(pages) * rlim_t(sysconf(_SC_PAGESIZE)) + rlim_t(headroom);
  if (lim.rlim_max != RLIM_INFINITY && want > lim.rlim_max) want = lim.rlim_max;
  lim.rlim_cur = want;
  if (setrlimit(RLIMIT_AS, &lim) != 0) throw std::runtime_error("setrlimit(RLIMIT_AS) failed");
}

AddressSpaceLimit::~AddressSpaceLimit() {
  struct rlimit lim {};
  getrlimit(RLIMIT_AS, &lim);
  lim.rlim_cur = rlim_t(old_soft_);
  setrlimit(RLIMIT_AS, &lim);
}

}  // namespace funco::test
