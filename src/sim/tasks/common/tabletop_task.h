// TabletopTask: the shared episode machinery of the MuJoCo families of spec §2-§6 (ShellGame,
// Intercept, InterceptGrab, Rotate, TakeItBack). A family subclasses it and fills in five
// hooks; the base owns the model, the data, the renderer, the step loop, action checks and
// clipping, truncation/termination, success_once and the timers.
//
// Step contract (spec §1.3, §1.6, §1.8), for an action a_t:
//   1. a_t checked finite (core::Error naming the index otherwise), clipped to [-1, 1], and
//      replaced by zeros while ActionsFrozen();
//   2. IK to joint targets, then 5 substeps of StepWithDrives, each followed by AfterSubstep()
//      (kinematic holds: hidden bodies, the ShellGame ball following its cup);
//   3. ++t, then Transition() (phase logic and stage latches, as mujoco_mpc's
//      TransitionLocked), mj_forward;
//   4. Evaluate() gives success and the normalized dense reward of o_{t+1};
//      terminated = success && spec.success_terminates; truncated = t >= horizon.
// Reset(seed) = mj_resetData (every object at its parking pose), ResetPanda with stream 0,
// then ResetEpisode(seed, -1), Transition-free mj_forward. ResetCounterfactual passes the
// forced hidden answer to ResetEpisode (families without one ignore it).
//
// Common task parameters: "render" (1 = both 128×128 cameras, 0 = none) and "horizon"
// (0 = the family default). Families add their own; unknown names are an Error.
#pragma once

#include <array>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/rng.h"
#include "sim/mujoco_ptr.h"
#include "sim/panda.h"
#include "sim/renderer.h"
#include "sim/scene.h"
#include "sim/task.h"

namespace muvla::sim {

// Ids of scene object k ("obj<k>"): its body, and either its freejoint addresses or its
// mocap index.
struct ObjectIds {
  int body = -1;
  int qpos_adr = -1;  // free bodies
  int dof_adr = -1;
  int mocap = -1;     // mocap bodies
};

class TabletopTask : public Task {
 public:
  const TaskSpec& spec() const override { return spec_; }
  core::Observation Reset(uint64_t seed) override;
  core::Observation ResetCounterfactual(uint64_t seed, int cue_variant) override;
  StepResult Step(const core::Action& action) override;
  int elapsed_steps() const override { return t_; }
  bool success_once() const override { return success_once_; }
  bool done() const override { return terminated_ || t_ >= spec_.horizon; }
  std::string instruction() const override { return instruction_; }
  // Every scene object k ("obj<k>"), visible unless parked, rendered only in the hidden group 3
  // or hidden by the family (ObjectHidden).
  std::vector<ObjectPlace> ObjectPlaces() const override;

  // --- for tests, benchmarks and tools (not part of the Task contract)
  const mjModel* model() const { return model_.get(); }
  const mjData* data() const { return data_.get(); }
  const PandaIds& panda() const { return panda_; }
  const ObjectIds& object(int k) const { return objects_.at(size_t(k)); }
  // World position of object k's body (kinematics as of the last step).
  std::array<double, 3> ObjectPos(int k) const;
  std::array<double, 4> ObjectQuat(int k) const;
  // Linear velocity (world frame) of free body k; zeros for mocap bodies.
  std::array<double, 3> ObjectLinVel(int k) const;
  // Number of MuJoCo warnings raised in this instance's mjData since the last reset.
  int mujoco_warnings() const;
  double physics_seconds() const { return physics_s_; }
  double render_seconds() const { return render_s_; }

 protected:
  // `defaults` are the family's parameters with their default values (plus "render" and
  // "horizon", added here); `overrides` must name known keys. Call Init() from the subclass
  // constructor once the scene objects are known.
  TabletopTask(std::string name, std::string family, std::string instruction,
               int default_horizon, bool success_terminates, TaskParams defaults,
               const TaskParams& overrides);
  void Init(const std::vector<SceneObject>& objects);

  // --- hooks
  // Samples and places this episode's objects (arm already reset). `forced_cue` >= 0 replaces
  // the hidden answer (counterfactual reset); -1 = draw it.
  virtual void ResetEpisode(uint64_t seed, int forced_cue) = 0;
  virtual bool ActionsFrozen() const { return false; }
  virtual void AfterSubstep() {}
  // Whether the family hides object k from the cameras now although it is in the scene and
  // rendered (the ShellGame ball under its cup). Default: never.
  virtual bool ObjectHidden(int /*k*/) const { return false; }
  virtual void Transition() {}
  // Success of the current state and the normalized dense reward (1 on success).
  virtual bool Evaluate(const core::Action& applied, float* reward) = 0;

  // --- helpers for the families
  double Param(const std::string& key) const { return spec_.params.at(key); }
  void set_instruction(std::string s) { instruction_ = std::move(s); }
  // Free body k: pose and velocities (linear world frame, angular world frame).
  void SetFreePose(int k, const std::array<double, 3>& pos,
                   const std::array<double, 4>& quat = {1, 0, 0, 0},
                   const std::array<double, 3>& linvel = {0, 0, 0},
                   const std::array<double, 3>& angvel = {0, 0, 0});
  void SetMocapPose(int k, const std::array<double, 3>& pos,
                    const std::array<double, 4>& quat = {1, 0, 0, 0});
  bool ArmStatic() const { return ArmMaxQvel(data_.get(), panda_) <= kStaticQvel; }
  // Both finger pads touch body `body`, each with normal force ≥ min_force (mj_contactForce).
  bool IsGrasping(int body, double min_force) const;
  TcpPose Tcp() const { return ReadTcp(model_.get(), data_.get(), panda_); }
  // The TCP's orientation turned about world z so that the jaw (hand y) runs along the world
  // xy direction `dir`: of the two symmetric options, the one nearer the current yaw.
  std::array<double, 4> JawAlong(const std::array<double, 2>& dir) const;
  mjData* mutable_data() { return data_.get(); }

  TaskSpec spec_;
  int t_ = 0;

 private:
  core::Observation ResetImpl(uint64_t seed, int forced_cue);
  core::Observation Observe();

  std::string instruction_;
  SharedModel model_;
  MjDataPtr data_;
  MjDataPtr scratch_;
  PandaIds panda_;
  std::unique_ptr<Renderer> renderer_;
  std::vector<ObjectIds> objects_;
  std::vector<bool> rendered_;  // per object: BodyRendered
  std::array<int, 2> pad_geom_{-1, -1};
  bool render_ = true;
  bool terminated_ = false;
  bool success_once_ = false;
  double physics_s_ = 0, render_s_ = 0;
};

// Unit quaternion of a rotation by `yaw` about +z.
std::array<double, 4> YawQuat(double yaw);
// `q` (w, x, y, z) turned by `angle` about world z.
std::array<double, 4> TurnedAboutZ(const std::array<double, 4>& q, double angle);
// Yaw (z of the XYZ Euler angles, as ManiSkill's peg angle) of a (w, x, y, z) quaternion.
double QuatYaw(const std::array<double, 4>& q);
// Wraps an angle to (-π, π].
double WrapAngle(double a);
// Clips to [-1, 1] (action units).
float ClipUnit(double v);

}  // namespace muvla::sim
