// Tests for core/log and core/progress: level threshold skips formatting, duration format, the
// rate of a resumed run.
#include <chrono>
#include <cstdio>
#include <thread>

#include <gtest/gtest.h>

#include "core/log.h"
#include "core/progress.h"

namespace muvla::core {
namespace {

int g_formatted = 0;
struct Counted {};

}  // namespace
}  // namespace muvla::core

template <>
struct fmt::formatter<muvla::core::Counted> : fmt::formatter<int> {
  auto format(const muvla::core::Counted&, fmt::format_context& ctx) const {
    ++muvla::core::g_formatted;
    return fmt::formatter<int>::format(1, ctx);
  }
};

namespace muvla::core {
namespace {

TEST(LogTest, BelowThresholdIsNotFormatted) {
  LogLevel old = GetLogLevel();
  SetLogLevel(LogLevel::kWarn);
  g_formatted = 0;
  LOG_DBG("{}", Counted{});
  LOG_INF("{}", Counted{});
  EXPECT_EQ(g_formatted, 0);
  testing::internal::CaptureStderr();
  LOG_WRN("value {}", Counted{});
  std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(g_formatted, 1);
  EXPECT_EQ(err, "warning: value 1\n");
  SetLogLevel(old);
}

TEST(ProgressTest, FormatDuration) {
  EXPECT_EQ(FormatDuration(5.2), "5s");
  EXPECT_EQ(FormatDuration(72), "1m12s");
  EXPECT_EQ(FormatDuration(3 * 3600 + 5 * 60), "3h05m");
  EXPECT_EQ(FormatDuration(-1), "?");
}

TEST(ProgressTest, FinishPrintsCountsAndRate) {
  testing::internal::CaptureStderr();
  Progress p("collect", 10, /*interval_s=*/1000.0);
  p.Update(3);  // throttled: nothing yet
  p.Finish("ok");
  std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(err.rfind("collect  10/10  ", 0), 0u) << err;
  EXPECT_NE(err.find("it/s"), std::string::npos) << err;
  EXPECT_NE(err.find("ok\n"), std::string::npos) << err;
  EXPECT_EQ(err.find("3/10"), std::string::npos) << err;
}

TEST(ProgressTest, ResumedItemsDoNotCountIntoTheRate) {
  testing::internal::CaptureStderr();
  Progress p("train", 100, /*interval_s=*/0.0, /*first=*/90);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  p.Update(95);
  const std::string err = testing::internal::GetCapturedStderr();
  double rate = -1;
  ASSERT_EQ(std::sscanf(err.c_str(), "train  95/100  %lf it/s", &rate), 1) << err;
  // 5 items in >= 0.2 s: at most 25 it/s (counting the 90 resumed ones would give >= 95 / 0.2 s)
  EXPECT_GT(rate, 0.0) << err;
  EXPECT_LE(rate, 25.0) << err;
}

}  // namespace
}  // namespace muvla::core
