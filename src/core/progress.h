// A progress line for long-running commands: "label  123/1000  12.3 it/s  ETA 1m12s  extra".
// Prints to stderr at most every `interval_s` seconds (and at the end), so logs stay short.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace muvla::core {

class Progress {
 public:
  // `first` items were done before this process started (a resumed run): the line counts from
  // them, the rate and the ETA only from the items done here.
  Progress(std::string label, int64_t total, double interval_s = 2.0, int64_t first = 0);
  // Advances to `done` items; `extra` is appended to the line (e.g. "loss 0.123").
  void Update(int64_t done, const std::string& extra = "");
  void Finish(const std::string& extra = "");
  double ElapsedSeconds() const;

 private:
  void Print(int64_t done, const std::string& extra, bool final_line);
  std::string label_;
  int64_t total_;
  double interval_s_;
  int64_t first_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_print_;
  bool printed_ = false;
};

std::string FormatDuration(double seconds);

}  // namespace muvla::core
