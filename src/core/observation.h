// The observation and action contracts shared by every layer: a Task produces an Observation,
// an episode file stores it, a Policy consumes it and answers with an Action.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/image.h"

namespace muvla::core {

constexpr int kActionDim = 7;   // [dx, dy, dz, droll, dpitch, dyaw, gripper], each in [-1, 1]
constexpr int kProprioDim = 7;  // [tcp x, y, z, roll, pitch, yaw, gripper opening]

using Action = std::array<float, kActionDim>;
using Proprio = std::array<float, kProprioDim>;

struct Observation {
  // Named camera images in a fixed order (default: "base", then "wrist"); uint8 H×W×3, upright.
  std::vector<std::pair<std::string, Image>> cameras;
  Proprio proprio{};
  std::string instruction;
  int step = 0;            // env steps taken since reset (o_t is seen after t steps)
  std::string phase;       // task-defined phase name, e.g. "cue", "empty", "act"

  const Image& camera(const std::string& name) const;  // throws Error listing the cameras
};

}  // namespace muvla::core
