// Strict fixture for simulator tests: any MuJoCo warning (process-global handler) or per-data
// warning counter fails the test. Helpers shared by the sim tests.
#pragma once

#include <mutex>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include "sim/task.h"
#include "sim/tasks/common/cue_recall.h"

namespace muvla::sim::testing {

inline std::mutex g_warning_mutex;
inline std::vector<std::string> g_warnings;

inline void RecordWarning(const char* msg) {
  std::lock_guard<std::mutex> lock(g_warning_mutex);
  g_warnings.emplace_back(msg);
}

// The Remember* ids of the registry (every MuJoCo task this suite covers).
inline std::vector<std::string> MujocoTaskNames() {
  std::vector<std::string> names;
  for (const TaskEntry& e : Registry()) {
    if (e.family.rfind("Remember", 0) == 0) names.push_back(e.name);
  }
  return names;
}

class StrictMujocoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    mju_user_warning = &RecordWarning;
    std::lock_guard<std::mutex> lock(g_warning_mutex);
    g_warnings.clear();
  }
  void TearDown() override {
    std::lock_guard<std::mutex> lock(g_warning_mutex);
    for (const std::string& w : g_warnings) ADD_FAILURE() << "MuJoCo warning: " << w;
  }
  // Fails the test if the task's mjData recorded a warning.
  static void ExpectNoDataWarnings(const Task& task) {
    const auto* t = dynamic_cast<const CueRecallTask*>(&task);
    ASSERT_NE(t, nullptr);
    EXPECT_EQ(t->mujoco_warnings(), 0) << task.spec().name;
  }
};

}  // namespace muvla::sim::testing
