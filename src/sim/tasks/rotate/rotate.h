// RotateLenient{Pos, PosNeg}-VLA-v0 and RotateStrict{Pos, PosNeg}-VLA-v0 (spec §5): turn the
// blue peg by the angle written in the instruction; the current frame does not show how far it
// has turned, so the start orientation must be remembered.
//
// Scene (stream 1): peg = box 0.24 × 0.05 × 0.05 (half 0.12, 0.025, 0.025), RGB (12, 42, 160),
// free body lying flat at z = 0.025, xy ~ U[-0.1, 0.1]², yaw θ0 ~ U[0, 2π).
// Target angle (stream 2), rounded to binary16 as upstream stores it:
//   Pos:    U[0.1, π/2];
//   PosNeg: r ~ U[0, 1], |target| = 0.1 + r (π/4 - 0.1), positive iff r > 0.5 (upstream quirk:
//           positive targets lie in [25.4°, 45°], negative ones in [-25.4°, -5.7°]).
// Instruction (per episode, Task::instruction()): "Rotate the peg by {deg} degrees to match the
// target angle." (+ " while keeping the center of the peg in place" for Strict), deg = the
// target in degrees rounded to an integer (half to even), signed.
// Angle: yaw = z of the peg's XYZ Euler angles; relative = wrap(yaw - θ0);
// error = wrap(target - relative), wrap to (-π, π]; positive = counter-clockwise from above.
// Success: |error| < 0.1 ∧ static arm (Lenient); + |x - x0| < 0.05 ∧ |y - y0| < 0.05 (Strict).
// No phases, no freezing; horizon 60 (Lenient) / 90 (Strict); success never terminates.
// Parameters: strict (0/1), posneg (0/1), target (0 = sample; else a fixed angle in rad, for
// probes), horizon, render.
#pragma once

#include <memory>

#include "sim/task.h"

namespace muvla::sim {

std::unique_ptr<Task> MakeRotateTask(bool strict, bool posneg, const TaskParams& overrides);

template <bool kStrict, bool kPosNeg>
std::unique_ptr<Task> MakeRotate(const TaskParams& overrides) {
  return MakeRotateTask(kStrict, kPosNeg, overrides);
}

// Rounds to the nearest IEEE binary16 value (ties to even; normal range; used for the target).
double RoundToHalf(double v);

}  // namespace muvla::sim
