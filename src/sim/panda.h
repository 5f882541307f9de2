// The Panda arm of the tabletop world: ids resolved once from the model, the reset pose, the
// pd_ee_delta_pose action mapping (spec §1.3) and the TCP/proprio read-out (spec §1.5).
//
// Controller contract (spec §1.3, target relative to the *current* pose, use_target = False):
//   position: each of a[0..2] clipped to [-1, 1], ×0.1 m, world (= base) axes;
//   rotation: a[3..5] rescaled to L2 norm ≤ 1, ×0.1 rad, read as static XYZ Euler angles
//             (R = Rz·Ry·Rx), pre-multiplied onto the current TCP orientation (rotation about
//             the TCP, base-frame axes, right-handed: +yaw is counter-clockwise from above);
//   gripper:  a[6] clipped to [-1, 1] ↦ finger target -0.01 … 0.04 m (0 ↦ 0.015).
// The TCP target is turned into 7 joint targets by damped least squares IK (≤ 20 iterations
// on a scratch mjData, joint limits enforced at every iteration) and tracked over the 5
// substeps by the joint drives (StepWithDrives). Gravity (and Coriolis) forces on the arm are
// cancelled each substep through qfrc_applied (spec §1.2 choice).
#pragma once

#include <array>

#include <mujoco/mujoco.h>

#include "core/observation.h"
#include "core/rng.h"

namespace muvla::sim {

constexpr int kArmDof = 7;
constexpr double kPosScale = 0.1;        // m per unit action
constexpr double kRotScale = 0.1;        // rad per unit action
constexpr double kFingerLow = -0.01;     // finger target at gripper action -1
constexpr double kFingerHigh = 0.04;     // finger target at gripper action +1
constexpr double kStaticQvel = 0.2;      // is_static threshold, rad/s
constexpr double kResetQposNoise = 0.02; // rad, i.i.d. on the 7 arm joints

// Ids of the robot's joints, actuators, site and cameras, resolved by name.
struct PandaIds {
  std::array<int, kArmDof> qpos_adr{};
  std::array<int, kArmDof> dof_adr{};
  std::array<int, kArmDof> joint{};
  std::array<int, 2> finger_qpos_adr{};
  std::array<int, 2> finger_dof_adr{};
  std::array<int, kArmDof + 2> actuator{};
  int tcp_site = -1;
  int base_camera = -1;
  int wrist_camera = -1;
  int hand_body = -1;

  static PandaIds FromModel(const mjModel* m);  // throws Error naming a missing element
};

// The nominal reset configuration [0, 0, 0, -2π/3, 0, 2π/3, π/4].
std::array<double, kArmDof> PandaRestQpos();

// TCP pose of `d` (kinematics must be current).
struct TcpPose {
  std::array<double, 3> pos{};
  std::array<double, 4> quat{1, 0, 0, 0};  // (w, x, y, z)
};
TcpPose ReadTcp(const mjModel* m, const mjData* d, const PandaIds& ids);

// Standard roll/pitch/yaw (atan2/asin) of a (w, x, y, z) quaternion.
std::array<double, 3> QuatToRpy(const std::array<double, 4>& q);

// [tcp xyz, roll, pitch, yaw, finger1 + finger2].
core::Proprio ReadProprio(const mjModel* m, const mjData* d, const PandaIds& ids);

// Max |q̇| over the 7 arm joints.
double ArmMaxQvel(const mjData* d, const PandaIds& ids);

// Puts the arm at rest qpos + N(0, 0.02²) per joint (drawn from `rng`, 7 draws), fingers at
// 0.04, zero velocity, zero motor commands.
void ResetPanda(const mjModel* m, mjData* d, const PandaIds& ids, core::Rng* rng);

// Joint position targets of the 7 arm joints then the 2 fingers.
using JointTargets = std::array<double, kArmDof + 2>;
constexpr double kDriveStiffness = 1000;
constexpr double kDriveDamping = 100;   // = the joints' MuJoCo damping
constexpr double kDriveForceLimit = 100;

// Computes the joint targets for `action` (already validated as finite) from the current state
// of `d`. `scratch` is an mjData of the same model used by the IK.
void ApplyEeDeltaPose(const mjModel* m, const mjData* d, mjData* scratch, const PandaIds& ids,
                      const core::Action& action, JointTargets* targets);

// Targets equal to the current joint positions (arm) and finger positions.
JointTargets CurrentJointTargets(const mjData* d, const PandaIds& ids);

// One physics substep: mj_step1; drive commands; gravity compensation on the arm through
// qfrc_applied; mj_step2. Drive: the joint's damping (-100 q̇, implicit) plus a motor command
// clamp(1000 (target - q), -100 + 100 q̇, 100 + 100 q̇), so that stiffness + damping together
// stay within ±100 (the PhysX drive force limit).
void StepWithDrives(const mjModel* m, mjData* d, const PandaIds& ids, const JointTargets& targets);

// The rotation-action vector that turns orientation `from` into `to` (world-frame axis-angle,
// in action units: radians / 0.1). Used by experts and tests.
std::array<double, 3> RotationActionBetween(const std::array<double, 4>& from,
                                            const std::array<double, 4>& to);

}  // namespace muvla::sim
