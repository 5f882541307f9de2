// The Task interface: one contract for the MuJoCo tasks and the procedural ones (delayed-cue).
//
// A Task is created from a TaskSpec (read-only description) and owns its episode state: one
// instance is used by one thread at a time; many instances may step in parallel threads
// (MuJoCo tasks share a read-only compiled model; each instance owns its mjData and renderer).
//
// Lifecycle: Reset(seed) -> Observation o_0; then Step(a_t) -> o_{t+1} until Done().
// Episode i of the benchmark protocol is seeded 4242424242 + i; seeds are uint64.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/observation.h"

namespace muvla::sim {

// Read-only description of a task variant. Parameters (number of candidates, phase lengths,
// palettes, ball speeds...) are values, so probes and sweeps are configurations.
struct TaskSpec {
  std::string name;         // registry id, e.g. "RememberColor5-VLA-v0"
  std::string family;       // e.g. "RememberColor"
  int horizon = 0;          // max env steps (truncation)
  std::string instruction;  // language instruction (may be templated per episode: see Task)
  std::vector<std::string> cameras{"base", "wrist"};
  int image_size = 128;     // square camera images
  bool success_terminates = false;
  std::map<std::string, double> params;  // task parameters with their resolved values
};

struct StepResult {
  core::Observation observation;
  bool success = false;      // success at this step
  bool terminated = false;   // episode ended by the task (ShellGame success)
  bool truncated = false;    // horizon reached
  float reward = 0.0f;       // normalized dense reward when the task defines one, else success
};

// Where one of the task's objects is now (world frame, m; its body origin) and whether the
// sensor cameras can see it: in the scene (not parked), rendered (not only in the hidden group
// 3) and not hidden by the task (the ShellGame ball under its cup). Privileged: for the
// perception stage's object and heatmap losses, recorded per step by `muvla collect`; never part
// of the observation.
struct ObjectPlace {
  std::array<double, 3> pos{0, 0, 0};
  bool visible = false;
};

class Task {
 public:
  virtual ~Task() = default;
  virtual const TaskSpec& spec() const = 0;

  // Starts an episode. Same seed -> bit-identical episode.
  virtual core::Observation Reset(uint64_t seed) = 0;
  // Same seed as Reset(seed) with only the latent cue (the hidden answer) changed to
  // `cue_variant` (0-based; values beyond the task's number of answers wrap). Used by the leak
  // test: after the cue phase, observations under zero actions must be bit-identical.
  virtual core::Observation ResetCounterfactual(uint64_t seed, int cue_variant) = 0;
  // Applies one action (7 floats in [-1, 1]; NaN or wrong values -> core::Error).
  virtual StepResult Step(const core::Action& action) = 0;

  // The privileged scripted expert's action for the current state (deterministic).
  virtual core::Action ExpertAction() = 0;
  // Every tracked object of the task now, slot k by identity (the same object in every episode
  // of the task: docs/TASKS.md, "Object tracks"); empty for a task that tracks none.
  virtual std::vector<ObjectPlace> ObjectPlaces() const { return {}; }

  virtual int elapsed_steps() const = 0;
  virtual bool success_once() const = 0;
  virtual bool done() const = 0;              // terminated or truncated
  virtual std::string phase() const = 0;
  virtual std::string instruction() const = 0;  // this episode's instruction
  // Per-episode latent values worth recording (e.g. "cue_steps", "empty_steps", "target").
  // A task whose expert drives to a fixed place may add the privileged goal: "goal_x",
  // "goal_y", "goal_z" (world frame, m) and "goal_from" (the first step at which the goal can
  // be seen); training's auxiliary goal loss reads them (TrainConfig::goal_loss_weight).
  virtual std::map<std::string, double> episode_info() const = 0;
  // What the policy did in the episode so far, for evaluation to record next to success and
  // average per task, so only values whose mean reads (rates, distances): e.g. the cue-recall
  // tasks' "chosen_correct", whether the candidate the arm came closest to is the target. Not
  // training data: datasets record episode_info() only. Empty for a task that defines none.
  virtual std::map<std::string, double> episode_outcome() const { return {}; }
};

// Overrides of task parameters by name (e.g. {"cue_steps", 10}); unknown names -> Error.
using TaskParams = std::map<std::string, double>;

struct TaskEntry {
  std::string name;
  std::string family;
  std::unique_ptr<Task> (*make)(const TaskParams& overrides);
};

// The explicit registry (registry.cc), one line per task.
const std::vector<TaskEntry>& Registry();
// Case-insensitive lookup; an unknown name throws Error listing the valid names.
const TaskEntry& FindTask(const std::string& name);
std::unique_ptr<Task> MakeTask(const std::string& name, const TaskParams& overrides = {});

}  // namespace muvla::sim
