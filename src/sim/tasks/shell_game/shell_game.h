// ShellGame{Touch, Push, Pick}-VLA-v0 (spec §2): remember which of three upside-down mugs
// covers the red ball, then touch / push forward / pick up that mug.
//
// Scene: three mugs (hollow primitive shells at the YCB 025_mug size ×1.3: radius 0.0605,
// height 0.105, wall 6 mm, closed end up, a handle tab on the model +x), one fixed orientation
// for all three ((0, 1, 0.5, 0) Touch/Push, (0, 1, 2.5, 0) Pick); the red ball (r 0.02) under
// cup k ~ U{0, 1, 2}; for Push/Pick a green goal sphere (r 0.05) in the camera-hidden group 3.
// Layout: centre cup xy ~ U[-0.1, 0.1]², cups at centre + (0, -0.2 / 0 / +0.2).
//
// Timeline: C = cue_steps ~ U{1..5}. t < C ("cue"): mugs hidden (parked, frozen), only the
// ball visible; t ≥ C ("act"): mugs revealed in place with zero velocity. Actions are zeros
// while t < C. The ball is held kinematically 0.5 mm above the table (never in contact) at
// the xy of its cup while that cup stays within 5 cm of its resting height (upstream fb941ddc:
// the ball stays with a pushed cup and is left on the table when the cup is lifted, then it
// is a free body). So physics after the cue is independent of k (leak test).
//
// Success (masked by t ≥ C; success terminates the episode):
//   Touch: ||cup_k origin - TCP|| ≤ 0.08 ∧ static ∧ max xy displacement of every mug since
//          t = C ≤ 0.05;
//   Push:  ||goal - cup_k origin|| ≤ 0.08 ∧ static, goal = ball0 + (0.10, 0, 0.025);
//   Pick:  ||goal - cup_k origin|| ≤ 0.08 ∧ static, goal = ball0 + (0, 0, 0.125).
// Parameters: cue_steps (0 = sample), cue_min, cue_max, horizon (30), render.
// Random streams: 0 arm, 1 cue length, 2 ball cup, 3 layout; the counterfactual reset
// replaces only stream 2's draw.
#pragma once

#include <memory>

#include "sim/task.h"

namespace muvla::sim {

enum class ShellGameMode { kTouch = 0, kPush = 1, kPick = 2 };

std::unique_ptr<Task> MakeShellGameTask(ShellGameMode mode, const TaskParams& overrides);

template <ShellGameMode M>
std::unique_ptr<Task> MakeShellGame(const TaskParams& overrides) {
  return MakeShellGameTask(M, overrides);
}

}  // namespace muvla::sim
