// LiberoLong0-v0 … LiberoLong9-v0 (docs/TASKS.md, "LIBERO-style suites"), after LIBERO-Long
// (LIBERO-10): two goals in one instruction, in the Goal suite's scene. Both must hold at once
// at the end; the first one's result stays in view (nothing is hidden or parked), so the suite
// is fully observable. Horizon 240 steps (12 s); the episode ends on success.
#pragma once

#include <memory>

#include "sim/task.h"

namespace muvla::sim {

std::unique_ptr<Task> MakeLiberoLong(int index, const TaskParams& overrides);

}  // namespace muvla::sim
