// The tabletop world as MJCF text, written by muvla (no third-party assets), and the cache of
// compiled models.
//
// World (spec §1.1, §1.2, §1.4; formats-and-platform §9.8):
//   - table: box half-sizes (0.6045, 1.209, 0.4598) at (-0.12, 0, -0.4598), top face z = 0;
//     ground plane at z = -0.9196; friction 0.3, density 1000, condim 3;
//   - Panda built from capsules with the real kinematic chain and joint limits, base at
//     (-0.615, 0, 0) facing +x; joint drives: total force clamp(1000 (target - q) - 100 q̇, ±100);
//     two slide fingers 0-0.04 m with actuators ctrlrange [-0.01, 0.04];
//     site "tcp" 0.1034 m along the hand axis; camera "wrist" on the hand;
//   - camera "base": pos (0.3, 0, 0.6) looking at (-0.1, 0, 0.1), fovy 90;
//   - timestep 0.01 (100 Hz), 5 substeps per 20 Hz control step (driven by the Task);
//   - offscreen buffer 128×128; no shadows (a hidden object must never cast one).
//
// Objects: each SceneObject becomes one free body "obj<k>" made of primitive geoms (or a mocap
// body "obj<k>" when SceneObject::mocap). Its
// default pose (qpos0) is its parking pose far above the scene (ParkingPosition), outside
// every camera's frustum (zfar 100 m) and away from every other body, so "hidden" needs no
// change to the shared mjModel.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "sim/mujoco_ptr.h"

namespace muvla::sim {

// One primitive geom of an object, in the object's body frame.
struct GeomSpec {
  std::string type;                        // "box", "sphere", "cylinder", "capsule"
  std::array<double, 3> size{0, 0, 0};     // MJCF size (unused entries ignored)
  std::array<double, 3> pos{0, 0, 0};
  std::array<double, 4> quat{1, 0, 0, 0};  // (w, x, y, z)
  bool use_fromto = false;                 // cylinders/capsules given by two end points
  std::array<double, 6> fromto{0, 0, 0, 0, 0, 0};
  // Optional per-geom settings (defaults leave the MJCF text unchanged):
  std::array<double, 3> rgb{-1, -1, -1};   // 0..1; negative = the object's colour
  int group = -1;                          // geom group; 3 = hidden from the sensor cameras
  bool visual_only = false;                // contype = conaffinity = 0 (for mocap bodies)
  double friction = -1;                    // sliding friction; negative = world default 0.3
};

struct SceneObject {
  std::vector<GeomSpec> geoms;
  std::array<double, 3> rgb{1, 1, 1};  // 0..1
  // A mocap body (kinematic, no joint, moved through mjData::mocap_pos/quat) instead of a
  // free body: used for flat targets and markers. Its parking pose is also its body pos.
  bool mocap = false;
};

// Where hidden object k is parked (its qpos0): z = 1000 m, 1 m apart in x.
std::array<double, 3> ParkingPosition(int k);
// Whether a body at `pos` is parked (above every camera's view, as ParkingPosition puts it).
bool IsParked(const std::array<double, 3>& pos);
// Whether the sensor cameras render any geom of `body` (one outside the hidden group 3).
bool BodyRendered(const mjModel* m, int body);

// The full MJCF document for the tabletop world with these objects.
std::string BuildTabletopXml(const std::vector<SceneObject>& objects);

// Compiles `xml` once per process and returns the shared read-only model (thread-safe; the
// same text returns the same model). Throws Error with MuJoCo's message on a bad document.
SharedModel CompileModel(const std::string& xml);

// Installs muvla's MuJoCo error handler (throws core::Error) and, unless a handler is already
// set (tests install a strict one), a warning handler that logs to stderr. Idempotent.
void InstallMujocoHandlers();

}  // namespace muvla::sim
