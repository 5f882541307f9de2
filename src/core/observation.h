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

// A camera's pose in the world frame at one step, as MuJoCo reports it: the optical centre,
// the rotation whose columns are the camera's x (image right), y (image up) and z (backwards:
// the camera looks along -z) axes, and the vertical field of view. Square images only.
struct CameraPose {
  std::array<double, 3> pos{0, 0, 0};
  std::array<double, 9> xmat{1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major 3×3 (mjData::cam_xmat)
  double fovy_deg = 90;
};

// Where world point p lands in a square image of this camera: (u, v) in [-1, 1]² across the
// whole frame (u right, v down; the same convention as the keypoint encoder's soft-argmax).
// Returns false for a point at or behind the camera's plane (u, v are then left unchanged).
// A point outside the frustum returns true with |u| or |v| > 1.
bool ProjectToImage(const CameraPose& camera, const std::array<double, 3>& p, double* u,
                    double* v);

struct Observation {
  // Named camera images in a fixed order (default: "base", then "wrist"); uint8 H×W×3, upright.
  std::vector<std::pair<std::string, Image>> cameras;
  // Each camera's pose, in the order of `cameras`; empty when the source has none
  // (procedural tasks, old episode files).
  std::vector<CameraPose> camera_poses;
  Proprio proprio{};
  std::string instruction;
  int step = 0;            // env steps taken since reset (o_t is seen after t steps)
  std::string phase;       // task-defined phase name, e.g. "cue", "empty", "act"

  const Image& camera(const std::string& name) const;  // throws Error listing the cameras
};

}  // namespace muvla::core
