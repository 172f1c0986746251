// Progress lines: items resumed from an earlier run count as done but not toward the rate.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>

#include "pipeline/core/progress.hpp"

using namespace funco;

TEST(Progress, ResumedItemsAreLeftOutOfTheRate) {
  testing::internal::CaptureStderr();
  {
    Progress p("pairs", 1000010);
    p.resume(1000000);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    p.tick(10);
  }
  const std::string out = testing::internal::GetCapturedStderr();
  const auto at = out.rfind("1000010/1000010 (");
  ASSERT_NE(at, std::string::npos) << out;
  const double rate = std::strtod(out.c_str() + at + 17, nullptr);
  EXPECT_GT(rate, 0) << out;
  EXPECT_LT(rate, 10 / 0.02 * 1.01) << out;  // 10 items in >= 20 ms, not a million
}
