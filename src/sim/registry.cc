// The task registry: one explicit line per task, one include per family. Adding a task = one
// folder under sim/tasks/ plus one line here. No static self-registration.
#include <algorithm>
#include <cctype>

#include "core/error.h"
#include "sim/task.h"
#include "sim/tasks/delayed_cue/delayed_cue.h"
#include "sim/tasks/remember_color/remember_color.h"
#include "sim/tasks/remember_shape/remember_shape.h"
#include "sim/tasks/remember_shape_and_color/remember_shape_and_color.h"
#include "sim/tasks/intercept/intercept.h"
#include "sim/tasks/libero_goal/libero_goal.h"
#include "sim/tasks/libero_long/libero_long.h"
#include "sim/tasks/libero_object/libero_object.h"
#include "sim/tasks/libero_spatial/libero_spatial.h"
#include "sim/tasks/rotate/rotate.h"
#include "sim/tasks/shell_game/shell_game.h"
#include "sim/tasks/take_it_back/take_it_back.h"

namespace muvla::sim {

const std::vector<TaskEntry>& Registry() {
  static const std::vector<TaskEntry> kTasks = {
      // procedural tasks (no MuJoCo): exercise the whole pipeline in seconds
      {"DelayedCue3-v0", "DelayedCue", &MakeDelayedCue<3>},
      {"DelayedCue5-v0", "DelayedCue", &MakeDelayedCue<5>},
      {"DelayedCueShuffled3-v0", "DelayedCue", &MakeDelayedCue<3, true>},
      // MIKASA-Robo-VLA object-memory tasks (spec §7-§9)
      {"RememberColor3-VLA-v0", "RememberColor", &MakeRememberColor<3>},
      {"RememberColor5-VLA-v0", "RememberColor", &MakeRememberColor<5>},
      {"RememberColor9-VLA-v0", "RememberColor", &MakeRememberColor<9>},
      {"RememberShape3-VLA-v0", "RememberShape", &MakeRememberShape<3>},
      {"RememberShape5-VLA-v0", "RememberShape", &MakeRememberShape<5>},
      {"RememberShape9-VLA-v0", "RememberShape", &MakeRememberShape<9>},
      {"RememberShapeAndColor3x2-VLA-v0", "RememberShapeAndColor", &MakeRememberShapeAndColor<3, 2>},
      {"RememberShapeAndColor3x3-VLA-v0", "RememberShapeAndColor", &MakeRememberShapeAndColor<3, 3>},
      {"RememberShapeAndColor5x3-VLA-v0", "RememberShapeAndColor", &MakeRememberShapeAndColor<3, 5>},
      // MIKASA-Robo-VLA spatial-memory tasks (spec §2-§6)
      {"ShellGameTouch-VLA-v0", "ShellGame", &MakeShellGame<ShellGameMode::kTouch>},
      {"ShellGamePush-VLA-v0", "ShellGame", &MakeShellGame<ShellGameMode::kPush>},
      {"ShellGamePick-VLA-v0", "ShellGame", &MakeShellGame<ShellGameMode::kPick>},
      {"InterceptSlow-VLA-v0", "Intercept", &MakeIntercept<BallSpeed::kSlow>},
      {"InterceptMedium-VLA-v0", "Intercept", &MakeIntercept<BallSpeed::kMedium>},
      {"InterceptFast-VLA-v0", "Intercept", &MakeIntercept<BallSpeed::kFast>},
      {"InterceptGrabSlow-VLA-v0", "InterceptGrab", &MakeInterceptGrab<BallSpeed::kSlow>},
      {"InterceptGrabMedium-VLA-v0", "InterceptGrab", &MakeInterceptGrab<BallSpeed::kMedium>},
      {"InterceptGrabFast-VLA-v0", "InterceptGrab", &MakeInterceptGrab<BallSpeed::kFast>},
      {"RotateLenientPos-VLA-v0", "Rotate", &MakeRotate<false, false>},
      {"RotateLenientPosNeg-VLA-v0", "Rotate", &MakeRotate<false, true>},
      {"RotateStrictPos-VLA-v0", "Rotate", &MakeRotate<true, false>},
      {"RotateStrictPosNeg-VLA-v0", "Rotate", &MakeRotate<true, true>},
      {"TakeItBack-VLA-v0", "TakeItBack", &MakeTakeItBack},
      // LIBERO-style suites: fully observable, one instruction each (docs/TASKS.md)
      {"LiberoSpatial0-v0", "LiberoSpatial", &MakeLiberoSuiteTask<&MakeLiberoSpatial, 0>},
      {"LiberoSpatial1-v0", "LiberoSpatial", &MakeLiberoSuiteTask<&MakeLiberoSpatial, 1>},
      {"LiberoSpatial2-v0", "LiberoSpatial", &MakeLiberoSuiteTask<&MakeLiberoSpatial, 2>},
      {"LiberoSpatial3-v0", "LiberoSpatial", &MakeLiberoSuiteTask<&MakeLiberoSpatial, 3>},
      {"LiberoSpatial4-v0", "LiberoSpatial", &MakeLiberoSuiteTask<&MakeLiberoSpatial, 4>},
      {"LiberoSpatial5-v0", "LiberoSpatial", &MakeLiberoSuiteTask<&MakeLiberoSpatial, 5>},
      {"LiberoSpatial6-v0", "LiberoSpatial", &MakeLiberoSuiteTask<&MakeLiberoSpatial, 6>},
      {"LiberoSpatial7-v0", "LiberoSpatial", &MakeLiberoSuiteTask<&MakeLiberoSpatial, 7>},
      {"LiberoSpatial8-v0", "LiberoSpatial", &MakeLiberoSuiteTask<&MakeLiberoSpatial, 8>},
      {"LiberoSpatial9-v0", "LiberoSpatial", &MakeLiberoSuiteTask<&MakeLiberoSpatial, 9>},
      {"LiberoObject0-v0", "LiberoObject", &MakeLiberoSuiteTask<&MakeLiberoObject, 0>},
      {"LiberoObject1-v0", "LiberoObject", &MakeLiberoSuiteTask<&MakeLiberoObject, 1>},
      {"LiberoObject2-v0", "LiberoObject", &MakeLiberoSuiteTask<&MakeLiberoObject, 2>},
      {"LiberoObject3-v0", "LiberoObject", &MakeLiberoSuiteTask<&MakeLiberoObject, 3>},
      {"LiberoObject4-v0", "LiberoObject", &MakeLiberoSuiteTask<&MakeLiberoObject, 4>},
      {"LiberoObject5-v0", "LiberoObject", &MakeLiberoSuiteTask<&MakeLiberoObject, 5>},
      {"LiberoObject6-v0", "LiberoObject", &MakeLiberoSuiteTask<&MakeLiberoObject, 6>},
      {"LiberoObject7-v0", "LiberoObject", &MakeLiberoSuiteTask<&MakeLiberoObject, 7>},
      {"LiberoObject8-v0", "LiberoObject", &MakeLiberoSuiteTask<&MakeLiberoObject, 8>},
      {"LiberoObject9-v0", "LiberoObject", &MakeLiberoSuiteTask<&MakeLiberoObject, 9>},
      {"LiberoGoal0-v0", "LiberoGoal", &MakeLiberoSuiteTask<&MakeLiberoGoal, 0>},
      {"LiberoGoal1-v0", "LiberoGoal", &MakeLiberoSuiteTask<&MakeLiberoGoal, 1>},
      {"LiberoGoal2-v0", "LiberoGoal", &MakeLiberoSuiteTask<&MakeLiberoGoal, 2>},
      {"LiberoGoal3-v0", "LiberoGoal", &MakeLiberoSuiteTask<&MakeLiberoGoal, 3>},
      {"LiberoGoal4-v0", "LiberoGoal", &MakeLiberoSuiteTask<&MakeLiberoGoal, 4>},
      {"LiberoGoal5-v0", "LiberoGoal", &MakeLiberoSuiteTask<&MakeLiberoGoal, 5>},
      {"LiberoGoal6-v0", "LiberoGoal", &MakeLiberoSuiteTask<&MakeLiberoGoal, 6>},
      {"LiberoGoal7-v0", "LiberoGoal", &MakeLiberoSuiteTask<&MakeLiberoGoal, 7>},
      {"LiberoGoal8-v0", "LiberoGoal", &MakeLiberoSuiteTask<&MakeLiberoGoal, 8>},
      {"LiberoGoal9-v0", "LiberoGoal", &MakeLiberoSuiteTask<&MakeLiberoGoal, 9>},
      {"LiberoLong0-v0", "LiberoLong", &MakeLiberoSuiteTask<&MakeLiberoLong, 0>},
      {"LiberoLong1-v0", "LiberoLong", &MakeLiberoSuiteTask<&MakeLiberoLong, 1>},
      {"LiberoLong2-v0", "LiberoLong", &MakeLiberoSuiteTask<&MakeLiberoLong, 2>},
      {"LiberoLong3-v0", "LiberoLong", &MakeLiberoSuiteTask<&MakeLiberoLong, 3>},
      {"LiberoLong4-v0", "LiberoLong", &MakeLiberoSuiteTask<&MakeLiberoLong, 4>},
      {"LiberoLong5-v0", "LiberoLong", &MakeLiberoSuiteTask<&MakeLiberoLong, 5>},
      {"LiberoLong6-v0", "LiberoLong", &MakeLiberoSuiteTask<&MakeLiberoLong, 6>},
      {"LiberoLong7-v0", "LiberoLong", &MakeLiberoSuiteTask<&MakeLiberoLong, 7>},
      {"LiberoLong8-v0", "LiberoLong", &MakeLiberoSuiteTask<&MakeLiberoLong, 8>},
      {"LiberoLong9-v0", "LiberoLong", &MakeLiberoSuiteTask<&MakeLiberoLong, 9>},
  };
  return kTasks;
}

static std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

const TaskEntry& FindTask(const std::string& name) {
  const std::string key = Lower(name);
  std::string names;
  for (const TaskEntry& entry : Registry()) {
    if (Lower(entry.name) == key) return entry;
    names += (names.empty() ? "" : ", ") + entry.name;
  }
  MUVLA_FAIL("unknown task '{}'; valid tasks: {}", name, names);
}

std::unique_ptr<Task> MakeTask(const std::string& name, const TaskParams& overrides) {
  return FindTask(name).make(overrides);
}

}  // namespace muvla::sim
