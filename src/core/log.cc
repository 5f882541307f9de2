// Leveled logging: threshold from MUVLA_LOG_LEVEL (read once), info/debug to stdout,
// warnings/errors to stderr. Each line is written with one fwrite so threads do not interleave
// within a line.
#include "core/log.h"

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

namespace muvla::core {

namespace {

LogLevel LevelFromEnv() {
  const char* env = std::getenv("MUVLA_LOG_LEVEL");
  if (env == nullptr) return LogLevel::kInfo;
  if (std::strcmp(env, "debug") == 0) return LogLevel::kDebug;
  if (std::strcmp(env, "warn") == 0) return LogLevel::kWarn;
  if (std::strcmp(env, "error") == 0) return LogLevel::kError;
  return LogLevel::kInfo;
}

std::atomic<int>& LevelStorage() {
  static std::atomic<int> level{int(LevelFromEnv())};
  return level;
}

}  // namespace

LogLevel GetLogLevel() { return LogLevel(LevelStorage().load(std::memory_order_relaxed)); }

void SetLogLevel(LogLevel level) { LevelStorage().store(int(level), std::memory_order_relaxed); }

void LogLine(LogLevel level, const std::string& line) {
  const char* prefix = "";
  FILE* stream = stdout;
  switch (level) {
    case LogLevel::kDebug:
      prefix = "debug: ";
      break;
    case LogLevel::kInfo:
      break;
    case LogLevel::kWarn:
      prefix = "warning: ";
      stream = stderr;
      break;
    case LogLevel::kError:
      prefix = "error: ";
      stream = stderr;
      break;
  }
  std::string out = prefix + line;
  if (out.empty() || out.back() != '\n') out += '\n';
  std::fwrite(out.data(), 1, out.size(), stream);
  std::fflush(stream);
}

}  // namespace muvla::core
