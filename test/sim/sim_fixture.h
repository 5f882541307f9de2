// Strict fixture for simulator tests: any MuJoCo warning (process-global handler) or per-data
// warning counter fails the test. Helpers shared by the sim tests.
#pragma once

#include <cctype>
#include <mutex>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include "sim/task.h"
#include "sim/tasks/common/cue_recall.h"
#include "sim/tasks/common/tabletop_task.h"

namespace muvla::sim::testing {

inline std::mutex g_warning_mutex;
inline std::vector<std::string> g_warnings;

inline void RecordWarning(const char* msg) {
  std::lock_guard<std::mutex> lock(g_warning_mutex);
  g_warnings.emplace_back(msg);
}

// The Remember* ids of the registry (the cue-recall tasks, CueRecallTask).
inline std::vector<std::string> RememberTaskNames() {
  std::vector<std::string> names;
  for (const TaskEntry& e : Registry()) {
    if (e.family.rfind("Remember", 0) == 0) names.push_back(e.name);
  }
  return names;
}

// Whether a registry family is one of the LIBERO-style suites (docs/TASKS.md).
inline bool IsLiberoFamily(const std::string& family) { return family.rfind("Libero", 0) == 0; }

// The spatial-memory ids of the registry (spec §2-§6, TabletopTask).
inline std::vector<std::string> TabletopTaskNames() {
  std::vector<std::string> names;
  for (const TaskEntry& e : Registry()) {
    if (e.family != "DelayedCue" && e.family.rfind("Remember", 0) != 0 &&
        !IsLiberoFamily(e.family)) {
      names.push_back(e.name);
    }
  }
  return names;
}

// The ids of the LIBERO-style suites, in registry order.
inline std::vector<std::string> LiberoTaskNames() {
  std::vector<std::string> names;
  for (const TaskEntry& e : Registry()) {
    if (IsLiberoFamily(e.family)) names.push_back(e.name);
  }
  return names;
}

// Every MuJoCo task of the registry (all but the procedural DelayedCue family): the 23 of
// MIKASA-Robo-VLA and the 40 of the LIBERO-style suites.
inline std::vector<std::string> MujocoTaskNames() {
  std::vector<std::string> names;
  for (const TaskEntry& e : Registry()) {
    if (e.family != "DelayedCue") names.push_back(e.name);
  }
  return names;
}

// Per-data MuJoCo warning count of a MuJoCo task (-1: not a MuJoCo task).
inline int DataWarnings(const Task& task) {
  if (const auto* t = dynamic_cast<const CueRecallTask*>(&task)) return t->mujoco_warnings();
  if (const auto* t = dynamic_cast<const TabletopTask*>(&task)) return t->mujoco_warnings();
  return -1;
}

// gtest parameter name for a task id ("ShellGamePush-VLA-v0" -> "ShellGamePush_VLA_v0").
inline std::string TestName(std::string n) {
  for (char& ch : n) {
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  }
  return n;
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
    EXPECT_EQ(DataWarnings(task), 0) << task.spec().name;
  }
};

}  // namespace muvla::sim::testing
