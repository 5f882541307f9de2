// Tests for core/log and core/progress: level threshold skips formatting, duration format.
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

}  // namespace
}  // namespace muvla::core
