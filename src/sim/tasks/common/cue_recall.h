// CueRecallTask: the shared mechanics of RememberColor, RememberShape and
// RememberShapeAndColor (spec §7-§9). The families differ only in their object set, layout
// rule and instruction, given by a CueRecallVariant; each family folder builds its variants.
//
// Timeline (spec §1.6): C = cue_steps, E = empty_steps, each ~ U{1..5} unless fixed.
//   t < C         phase "cue":   only the target object, at the table centre;
//   C ≤ t < C+E   phase "empty": empty table;
//   t ≥ C+E       phase "act":   all N objects at their candidate positions (revealed with zero
//                                velocity, then free physics).
//   Actions are replaced by zeros while t < C+E. o_t shows the phase of t.
// Hidden = parked far outside every camera frustum (ParkingPosition), pose rewritten with zero
// velocity after every substep, so nothing drifts and nothing collides. The visible cue object
// is held the same way, 0.5 mm above its resting height so it never enters the contact solver:
// the arm's trajectory is then independent of which object is the cue (no leak through
// physics).
//
// Success (spec §7): phase act, ||target body centre - TCP|| ≤ 0.05 m and max |q̇_arm| ≤ 0.2.
// Success does not terminate; truncation at the horizon (25).
// Reward (normalized dense, spec §7): [(1 - tanh 10d) + 0.5(1 - tanh 5|q̇|) + 0.5·static·placed
//   - penalty] / 3, penalty = 0.02 tanh(2|a|) + 0.05 tanh(5|a - a_prev|) + 0.01 tanh(2|q̇|)
//   (none for ShapeAndColor); 1 on success.
//
// Random streams (core::DeriveSeed(seed, k)): 0 arm noise, 1 phase lengths, 2 target,
// 3 layout jitter + permutation. The counterfactual reset replaces only stream 2's draw, so the
// scene after the cue is identical (leak test).
//
// Scripted expert (privileged: reads the target body's position):
//   1. zeros while t ≤ C+E (frozen phases plus one buffer step);
//   2. a proportional move of the TCP to a point expert_hover (default 0.02 m) above the target
//      centre, along a funnel whose height above the final point shrinks with the horizontal
//      distance (≤ 0.10 m), so the fingers never sweep through the neighbouring objects;
//   3. the orientation is held at its value at the reveal; the gripper action stays 0.
//   The success test is met by step ~C+E+8; the expert then keeps holding still.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "sim/mujoco_ptr.h"
#include "sim/panda.h"
#include "sim/renderer.h"
#include "sim/scene.h"
#include "sim/task.h"
#include "sim/tasks/common/shapes.h"

namespace muvla::sim {

enum class CueRecallLayout {
  kLineSpread,  // N = 3: a line along y, spread to ≈ {-0.2, 0, 0.2} (spec §7)
  kArc,         // N = 5, 9: arc of radius 0.3 about (-0.25, 0) (spec §7)
  kArcPaired,   // RememberShapeAndColor's arc rule (spec §9)
};

struct CueRecallObject {
  Shape shape = Shape::kCube;
  Colour colour{"Blue", {0, 0, 255}};
};

struct CueRecallVariant {
  std::string name;
  std::string family;
  std::string instruction;
  std::vector<CueRecallObject> objects;
  CueRecallLayout layout = CueRecallLayout::kArc;
  bool smoothness_penalty = true;
};

// Task parameters (TaskSpec::params, overridable by name; unknown names -> Error):
//   cue_steps, empty_steps   0 = sample U{min..max} per episode; > 0 = fixed (probes)
//   cue_min, cue_max, empty_min, empty_max   sampling ranges (1, 5)
//   horizon                  default 25, or C_max + E_max + 15 when that is longer
//   render                   1 = render both cameras (default), 0 = no images (fast checks)
//   name_target              1 = the instruction names the target (see instruction()), 0 = not
// Family-level parameters (num_candidates, palette) are resolved by the family's factory
// before the variant reaches this class.
class CueRecallTask : public Task {
 public:
  CueRecallTask(CueRecallVariant variant, const TaskParams& overrides);

  const TaskSpec& spec() const override { return spec_; }
  core::Observation Reset(uint64_t seed) override;
  core::Observation ResetCounterfactual(uint64_t seed, int cue_variant) override;
  StepResult Step(const core::Action& action) override;
  core::Action ExpertAction() override;
  // Candidate k (by identity, as info.object<k>_*), visible unless parked: the target during the
  // cue, none in the empty phase, all from the reveal on.
  std::vector<ObjectPlace> ObjectPlaces() const override;
  int elapsed_steps() const override { return t_; }
  bool success_once() const override { return success_once_; }
  bool done() const override { return t_ >= spec_.horizon; }
  std::string phase() const override;
  // The variant's instruction; with name_target = 1 its last words name the target instead
  // ("... then touch the red cube."): the answer in the language, so the task is fully
  // observable (a control for the read of a class, not a memory task). Set at each reset.
  std::string instruction() const override { return instruction_; }
  std::map<std::string, double> episode_info() const override;
  // After the reveal, with "chosen" the candidate whose centre the TCP came closest to in the act
  // phase: "chosen_correct" (1 when that is the target), "chosen_min_distance" and
  // "target_min_distance" (the TCP's closest approach to each, m; success needs <= 0.05 and a
  // static arm). So a failure reads as a wrong choice or as a right choice not completed.
  // Empty before the first act step.
  std::map<std::string, double> episode_outcome() const override;

  // --- for tests, benchmarks and tools (not part of the Task contract)
  const mjModel* model() const { return model_.get(); }
  const mjData* data() const { return data_.get(); }
  const PandaIds& panda() const { return panda_; }
  int target() const { return target_; }
  // Number of MuJoCo warnings raised in this instance's mjData since the last reset.
  int mujoco_warnings() const;
  // Seconds spent in physics (control + substeps) and rendering since construction.
  double physics_seconds() const { return physics_s_; }
  double render_seconds() const { return render_s_; }

 private:
  core::Observation ResetWithTarget(uint64_t seed, int forced_target);
  void Layout(core::Rng* rng);
  void HoldFrozenBodies();
  void SetBodyPose(int k, const std::array<double, 3>& pos);
  void UpdatePhase();
  core::Observation Observe();
  double TcpDistance(int k) const;  // TCP to object k's centre (m)

  CueRecallVariant variant_;
  TaskSpec spec_;
  SharedModel model_;
  MjDataPtr data_;
  MjDataPtr scratch_;
  PandaIds panda_;
  std::unique_ptr<Renderer> renderer_;
  std::vector<int> body_id_, qpos_adr_, dof_adr_;
  int fixed_cue_ = 0, fixed_empty_ = 0;
  int cue_min_ = 1, cue_max_ = 5, empty_min_ = 1, empty_max_ = 5;
  bool render_ = true;
  int name_target_ = 0;
  double expert_hover_ = 0.02;  // task parameter expert_hover (m)

  // episode state
  uint64_t seed_ = 0;
  int t_ = 0;
  int cue_steps_ = 0, empty_steps_ = 0;
  int target_ = 0;
  std::string instruction_;  // this episode's (instruction())
  bool success_once_ = false;
  std::vector<std::array<double, 3>> candidates_;  // candidate position of object k
  std::vector<bool> frozen_;                        // object k held at frozen_pose_[k]
  std::vector<std::array<double, 3>> frozen_pose_;
  std::vector<double> closest_;  // TCP's closest approach to object k in the act phase (m)
  core::Action prev_action_{};
  bool have_expert_ref_ = false;
  std::array<double, 4> expert_ref_quat_{1, 0, 0, 0};
  double physics_s_ = 0, render_s_ = 0;
};

}  // namespace muvla::sim
