#pragma once
#include <memory>
#include "sim/task.h"
namespace muvla::sim {
std::unique_ptr<Task> MakeDelayedCueTask(int num_candidates, const TaskParams& overrides);
template <int N>
std::unique_ptr<Task> MakeDelayedCue(const TaskParams& overrides) { return MakeDelayedCueTask(N, overrides); }
}  // namespace muvla::sim
