#pragma once
// Helpers shared by the test folders.
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace funco::test {

// The data folder, or empty when absent (tests then GTEST_SKIP with a message).
std::filesystem::path data_dir();

}  // namespace funco::test

// Skips the current test, naming why, when the real data folder is not available.
#define FUNCO_REQUIRE_DATA()                                                                     \
  do {                                                                                           \
    if (funco::test::data_dir().empty())                                                         \
      GTEST_SKIP() << "data folder not found (set FUNCO_DATA or place it at ../shared/data)";    \
  } while (0)
