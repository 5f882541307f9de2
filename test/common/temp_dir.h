// Scratch directories for tests: a fresh directory under ::testing::TempDir(), removed when the
// test binary exits (passing or failing), so repeated runs leave nothing behind in /tmp.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace muvla::testing {

// "<TempDir>muvla_<name>_<pid>", emptied and created now, removed at exit.
inline std::string ScratchDir(const std::string& name) {
  struct Registry {
    std::vector<std::string> dirs;
    ~Registry() {
      std::error_code ec;
      for (const std::string& d : dirs) std::filesystem::remove_all(d, ec);
    }
  };
  static Registry registry;
  const std::string dir = ::testing::TempDir() + "muvla_" + name + "_" + std::to_string(getpid());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  registry.dirs.push_back(dir);
  return dir;
}

}  // namespace muvla::testing
