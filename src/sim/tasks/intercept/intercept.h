// Intercept{Slow, Medium, Fast}-VLA-v0 (spec §3) and InterceptGrab{Slow, Medium, Fast}-VLA-v0
// (spec §4): a red ball (r 0.02) rolls along +y across the robot's front; deflect it onto the
// flat ring target (Intercept) or grasp it (InterceptGrab). The two families share the scene,
// the sampling and the interception plan, so one class serves both (a `grab` flag), as
// sibling variants do elsewhere; the registry lists them under their own family names.
//
// Scene / sampling (stream 1): x0 ~ U[-0.35, -0.05], y0 ~ U[-0.9, -0.65], z0 = 0.04
// (Intercept, dropped from 2r) or 0.02 (InterceptGrab); linear velocity (U[0, 0.05],
// U[v_min, v_max], 0), no spin (the ball slides briefly, then rolls at ≈ 5/7 of its speed:
// condim 3, no rolling friction). Intercept target: 5-ring red (194, 19, 22)/white, radius
// 0.1, visual only, at (x0 + 0.2, U[-0.2, 0.2], 0.001).
// Speeds (TaskParams v_min, v_max): Slow (0.25, 0.5), Medium (0.5, 0.75), Fast (0.75, 1.0).
// No phases, no freezing; horizon 60; success never terminates.
// Success: Intercept ||ball_xy - target_xy|| < 0.1 at the step; InterceptGrab both finger
// pads touch the ball with normal force ≥ 0.5 N each (mj_contactForce) ∧ static arm.
#pragma once

#include <memory>

#include "sim/task.h"

namespace muvla::sim {

enum class BallSpeed { kSlow = 0, kMedium = 1, kFast = 2 };

std::unique_ptr<Task> MakeInterceptTask(BallSpeed speed, bool grab, const TaskParams& overrides);

template <BallSpeed S>
std::unique_ptr<Task> MakeIntercept(const TaskParams& overrides) {
  return MakeInterceptTask(S, /*grab=*/false, overrides);
}
template <BallSpeed S>
std::unique_ptr<Task> MakeInterceptGrab(const TaskParams& overrides) {
  return MakeInterceptTask(S, /*grab=*/true, overrides);
}

}  // namespace muvla::sim
