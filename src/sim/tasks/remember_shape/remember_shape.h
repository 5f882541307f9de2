// RememberShape{3, 5, 9}-VLA-v0 (spec §8): remember the cue object's shape, then touch the
// object of the same shape. All objects blue; shapes = the first N of spec §8's table.
//
// Family parameters: num_candidates (2..9; N = 3 uses the line layout, else the arc).
#pragma once

#include <memory>

#include "sim/task.h"

namespace muvla::sim {

std::unique_ptr<Task> MakeRememberShapeTask(int num_candidates, const TaskParams& overrides);

template <int N>
std::unique_ptr<Task> MakeRememberShape(const TaskParams& overrides) {
  return MakeRememberShapeTask(N, overrides);
}

}  // namespace muvla::sim
