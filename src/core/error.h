// Errors: one exception type and one check macro that carries file:line.
//
// Every public entry point validates its inputs and throws muvla::core::Error with a message
// naming what was wrong, where, and (when useful) what to do about it. Nothing fails silently.
#pragma once

#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace muvla::core {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

// A command stopped on request (SIGTERM / SIGINT / SIGHUP, core::StopSignals) after saving what
// it had: main() exits with 128 + signal, as a shell does for a process the signal killed.
class Interrupted : public Error {
 public:
  Interrupted(const std::string& what, int signal) : Error(what), signal_(signal) {}
  int signal() const { return signal_; }

 private:
  int signal_;
};

// Throws Error("<message> [file:line]").
[[noreturn]] void Fail(const std::string& message, const char* file, int line);

}  // namespace muvla::core

// MUVLA_CHECK(cond, "format {}", args...): throws muvla::core::Error when cond is false.
#define MUVLA_CHECK(cond, ...)                                                  \
  do {                                                                          \
    if (!(cond)) ::muvla::core::Fail(fmt::format(__VA_ARGS__), __FILE__, __LINE__); \
  } while (0)

// MUVLA_FAIL("format {}", args...): throws unconditionally.
#define MUVLA_FAIL(...) ::muvla::core::Fail(fmt::format(__VA_ARGS__), __FILE__, __LINE__)
