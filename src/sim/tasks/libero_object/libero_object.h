// LiberoObject0-v0 … LiberoObject9-v0 (docs/TASKS.md, "LIBERO-style suites"), after
// LIBERO-Object: a different object to fetch in each task. Ten objects (cubes and cylinders in
// five colours); every episode shows the task's object and four others drawn at random, in a
// random order over five places, and the black bowl at its place. "Pick up the blue cylinder
// and place it in the bowl": the instruction names colour and shape, and only both identify
// the object. Horizon 120 steps (6 s); the episode ends on success.
#pragma once

#include <memory>

#include "sim/task.h"

namespace muvla::sim {

std::unique_ptr<Task> MakeLiberoObject(int index, const TaskParams& overrides);

}  // namespace muvla::sim
