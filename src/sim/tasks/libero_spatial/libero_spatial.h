// LiberoSpatial0-v0 … LiberoSpatial9-v0 (docs/TASKS.md, "LIBERO-style suites"), after
// LIBERO-Spatial: the same objects in ten layouts. Two identical blue cubes stand among a
// plate, a black bowl, a yellow cylinder and a green block; the instruction says which cube by
// where it is ("the blue cube between the plate and the bowl", "... closest to the robot",
// "... on the green block") and always asks to place it on the plate. Horizon 120 steps
// (6 s); the episode ends on success.
#pragma once

#include <memory>

#include "sim/task.h"

namespace muvla::sim {

std::unique_ptr<Task> MakeLiberoSpatial(int index, const TaskParams& overrides);

}  // namespace muvla::sim
