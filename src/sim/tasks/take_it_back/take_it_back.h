// TakeItBack-VLA-v0 (spec §6): push the green cube (edge 0.04) onto the red target; when the
// target turns purple, return the cube to where it started. The start region (blue ring)
// is in the camera-hidden geom group 3, so the start must be remembered.
//
// Sampling (stream 1): start xy = (U[-0.05, 0.05], k·0.1 + U[0, 0.05]), k ~ U{-1, 0, 1};
// goal xy = (U[0.2, 0.25], U[-0.025, 0.025]). Rings radius 0.08, visual only, z 0.001.
// Stage switch (Transition): once ||cube_xy - goal_xy|| < 0.08 has been seen (latched in
// Evaluate), the next observation shows the purple ring at the goal and no red ring, for good.
// Success: latched ∧ ||cube_xy - start_xy|| < 0.08. Horizon 60, no termination.
#pragma once

#include <memory>

#include "sim/task.h"

namespace muvla::sim {

std::unique_ptr<Task> MakeTakeItBack(const TaskParams& overrides);

}  // namespace muvla::sim
