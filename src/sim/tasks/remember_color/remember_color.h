// RememberColor{3, 5, 9}-VLA-v0 (spec §7): remember the cue cube's colour, then touch the cube
// of the same colour. N cubes (half-size 0.02) coloured with the first N palette entries.
//
// Family parameters (TaskParams, besides CueRecallTask's):
//   num_candidates  N (default: the variant's 3 / 5 / 9); N = 3 uses the line layout, else arc
//   palette         0 = the RememberColor palette (default), 1 = the OOD palette
//                   {Pink, Orange, Purple, Brown, White} (N ≤ 5)
#pragma once

#include <memory>

#include "sim/task.h"

namespace muvla::sim {

std::unique_ptr<Task> MakeRememberColorTask(int num_candidates, const TaskParams& overrides);

template <int N>
std::unique_ptr<Task> MakeRememberColor(const TaskParams& overrides) {
  return MakeRememberColorTask(N, overrides);
}

}  // namespace muvla::sim
