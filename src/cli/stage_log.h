// The progress lines of `muvla reproduce`'s stages.
#pragma once

#include <chrono>
#include <cstdio>
#include <string>

#include "core/progress.h"

namespace muvla::cli {

// "[reproduce i/N] what ..." when a stage starts and "[reproduce i/N] what: result (time)" when
// it ends. Stages may overlap (parallel trainings): each keeps the index it started with.
class StageLog {
 public:
  struct Stage {
    int index = 0;
    std::string what;
    std::chrono::steady_clock::time_point start;
  };
  explicit StageLog(int total) : total_(total) {}
  Stage Start(const std::string& what) {
    Stage s{++index_, what, std::chrono::steady_clock::now()};
    std::printf("[reproduce %d/%d] %s ...\n", s.index, total_, what.c_str());
    std::fflush(stdout);
    return s;
  }
  void Finish(const Stage& s, const std::string& result) {
    const double sec =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - s.start).count();
    std::printf("[reproduce %d/%d] %s: %s (%s)\n", s.index, total_, s.what.c_str(),
                result.c_str(), core::FormatDuration(sec).c_str());
    std::fflush(stdout);
  }
  // one stage at a time
  void Begin(const std::string& what) { current_ = Start(what); }
  void End(const std::string& result) { Finish(current_, result); }

 private:
  int total_, index_ = 0;
  Stage current_;
};

}  // namespace muvla::cli
