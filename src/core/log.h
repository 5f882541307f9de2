// Leveled logging. The level is checked before formatting. Info goes to stdout, warnings and
// errors to stderr. MUVLA_LOG_LEVEL=debug|info|warn|error sets the threshold.
#pragma once

#include <fmt/format.h>

namespace muvla::core {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarn = 2, kError = 3 };
LogLevel GetLogLevel();
void SetLogLevel(LogLevel level);
void LogLine(LogLevel level, const std::string& line);

}  // namespace muvla::core

#define MUVLA_LOG(level, ...)                                                     \
  do {                                                                            \
    if (int(level) >= int(::muvla::core::GetLogLevel()))                          \
      ::muvla::core::LogLine(level, fmt::format(__VA_ARGS__));                    \
  } while (0)
#define LOG_DBG(...) MUVLA_LOG(::muvla::core::LogLevel::kDebug, __VA_ARGS__)
#define LOG_INF(...) MUVLA_LOG(::muvla::core::LogLevel::kInfo, __VA_ARGS__)
#define LOG_WRN(...) MUVLA_LOG(::muvla::core::LogLevel::kWarn, __VA_ARGS__)
#define LOG_ERR(...) MUVLA_LOG(::muvla::core::LogLevel::kError, __VA_ARGS__)
