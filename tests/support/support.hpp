#pragma once
// Helpers shared by the test folders.
#include <filesystem>
#include <string>

#include <initializer_list>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "pipeline/core/error.hpp"

namespace funco::test {

// The data folder, or empty when absent (tests then GTEST_SKIP with a message).
std::filesystem::path data_dir();

// Expects f() to throw an InputError whose message contains every fragment.
template <class F>
void expect_input_error(F&& f, std::initializer_list<std::string> fragments) {
  try {
    f();
    ADD_FAILURE() << "no InputError thrown";
  } catch (const InputError& e) {
    for (auto& s : fragments) EXPECT_THAT(e.what(), ::testing::HasSubstr(s));
  }
}

// std::system's exit status of the command (128 when it did not exit).
int run_shell(const std::string& cmd);
// The prefix that starts a command on 2 local mpirun ranks (CI runs as root, a 1-core machine has 1 slot), or empty
// when mpirun is absent (the MPI tests then GTEST_SKIP with a message).
std::string mpirun_2();

// Limits the address space to what the process maps now plus `headroom` bytes while alive (the old limit comes
// back on destruction): a reader that allocates a size a file claims then throws std::bad_alloc, one that
// allocates what the data holds does not. Only for single-threaded sections of a test.
class AddressSpaceLimit {
 public:
  explicit AddressSpaceLimit(size_t headroom);
  ~AddressSpaceLimit();
  AddressSpaceLimit(const AddressSpaceLimit&) = delete;
  AddressSpaceLimit& operator=(const AddressSpaceLimit&) = delete;

 private:
  unsigned long long old_soft_ = 0;
};

}  // namespace funco::test

// Skips the current test, naming why, when mpirun is not installed.
#define FUNCO_REQUIRE_MPIRUN()                                                                   \
  do {                                                                                           \
    if (funco::test::mpirun_2().empty())                                                         \
      GTEST_SKIP() << "mpirun not found (apt-get install openmpi-bin): skipped";                 \
  } while (0)

// Skips the current test, naming why, when the real data folder is not available.
#define FUNCO_REQUIRE_DATA()                                                                     \
  do {                                                                                           \
    if (funco::test::data_dir().empty())                                                         \
      GTEST_SKIP() << "data folder not found (set FUNCO_DATA or place it at ../shared/data)";    \
  } while (0)
