// LiberoGoal0-v0 … LiberoGoal9-v0 (docs/TASKS.md, "LIBERO-style suites"), after LIBERO-Goal:
// one layout, ten goals. Every task shows the same scene (a red and a green cube, a yellow
// cylinder, a white plate and a black bowl, each within ±1 cm of its place), so the
// instruction is the only thing that says what to do: put a cube or the cylinder on the plate
// or in the bowl, stack one cube on the other, push the plate to the front or the bowl to the
// left. Horizon 120 steps (6 s); the episode ends on success.
#pragma once

#include <memory>

#include "sim/task.h"
#include "sim/tasks/common/libero_task.h"

namespace muvla::sim {

// The scene of the Goal and Long suites, without instruction or goals. Items: 0 red cube,
// 1 green cube, 2 yellow cylinder, 3 plate, 4 bowl.
LiberoTaskDef LiberoGoalScene();

std::unique_ptr<Task> MakeLiberoGoal(int index, const TaskParams& overrides);

}  // namespace muvla::sim
