// Small building blocks of the scripted experts (spec §2-§6): proportional Cartesian moves in
// action units, a descent funnel, and orientation holds. All outputs are clipped to [-1, 1].
#pragma once

#include <algorithm>
#include <array>
#include <cmath>

#include "core/observation.h"
#include "sim/panda.h"

namespace muvla::sim {

// `goal` raised by min(max_lift, slope · horizontal distance to `from`): the TCP descends only
// as it closes in, so the fingers do not sweep through neighbouring objects.
inline std::array<double, 3> FunnelGoal(const std::array<double, 3>& from,
                                        const std::array<double, 3>& goal, double slope,
                                        double max_lift) {
  const double dxy = std::hypot(goal[0] - from[0], goal[1] - from[1]);
  return {goal[0], goal[1], goal[2] + std::min(max_lift, slope * dxy)};
}

// a[0..2] = gain · (goal - pos) / 0.1 m, each component clipped to ±limit (≤ 1).
inline void SetPosition(core::Action* a, const std::array<double, 3>& goal,
                        const std::array<double, 3>& pos, double gain, double limit = 1.0) {
  for (int i = 0; i < 3; ++i) {
    const double v = gain * (goal[i] - pos[i]) / kPosScale;
    (*a)[i] = float(std::min(limit, std::max(-limit, v)));
  }
}

// a[3..5]: the rotation that turns `from` into `to` (clipped; the controller rescales the
// vector to norm ≤ 1, i.e. ≤ 0.1 rad per step).
inline void SetRotation(core::Action* a, const std::array<double, 4>& from,
                        const std::array<double, 4>& to) {
  const auto rot = RotationActionBetween(from, to);
  for (int i = 0; i < 3; ++i) (*a)[3 + i] = float(std::min(1.0, std::max(-1.0, rot[i])));
}

}  // namespace muvla::sim
