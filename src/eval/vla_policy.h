// VlaPolicy: a trained checkpoint as an eval::Policy, batched over environments.
//
// Receding horizon (default, chunk_exec = 1): one forward per env step, execute action 0 of
// the predicted chunk, update the memory every step. chunk_exec = N > 1: execute N actions
// open-loop; the memory then advances once per query (as in the paper's chunked mode).
// Memory update: TBPTT checkpoints overwrite with the read-out, EMA checkpoints blend with α.
// Images go through the evaluation path of the training pipeline (centre crop, no jitter);
// proprio is normalised with the checkpoint's statistics; actions are un-normalised and
// clipped to [-1, 1]. The recurrent state is an explicit value (memory()) that can be saved
// and restored.
#pragma once

#include <deque>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/benchmark.h"
#include "eval/policy.h"
#include "train/checkpoint.h"

namespace muvla::eval {

struct VlaPolicyOptions {
  int chunk_exec = 1;  // actions executed per query (1 = receding horizon)
  bool hard_goal = false;  // the goal pointer's argmax place, not its blend (VlaImpl::set_hard_goal)
  // The products' dtype (ModelConfig::compute; VlaImpl::set_compute): "" keeps the checkpoint's,
  // "float32" or "bfloat16" sets it. Not float32, it is part of the policy's name (results files
  // record it and refuse to resume under another).
  std::string compute = "";
};

// The recurrent state of every environment slot.
struct VlaPolicyState {
  torch::Tensor memory;                            // (num_envs, m, D) float32 on the CPU
  std::vector<std::vector<core::Action>> queued;   // per env: the chunk's actions still to execute
  std::vector<std::vector<float>> first_frames;    // per env: R3 models' 3×S×S first frame, or empty
};

class VlaPolicy final : public Policy {
 public:
  VlaPolicy(std::shared_ptr<train::LoadedCheckpoint> checkpoint, const VlaPolicyOptions& options);
  std::string name() const override;
  void Reset(int num_envs) override;
  void BeginEpisode(int env) override;
  std::vector<core::Action> Act(const std::vector<PolicyInput>& inputs) override;

  // Everything Act depends on besides the observations: a copy, and its restoration (saving an
  // episode's memory, an intervention, moving a client's episode). SetState checks every size
  // against the model and the current number of environments (Reset first).
  VlaPolicyState State() const;
  void SetState(const VlaPolicyState& state);
  int num_envs() const { return int(queues_.size()); }
  const VlaPolicyOptions& options() const { return options_; }
  const train::LoadedCheckpoint& checkpoint() const { return *ck_; }
  // The model itself (a handle sharing it): to read its attention (diag/recorder.h).
  model::Vla model() const { return ck_->model; }

 private:
  std::shared_ptr<train::LoadedCheckpoint> ck_;
  VlaPolicyOptions options_;
  torch::Tensor memory_;
  std::vector<std::deque<core::Action>> queues_;
  std::vector<std::vector<float>> first_frames_;  // per env, 3×S×S (R3 models)
};

// The checkpoint at `path` (a run directory with 'latest', a step folder or a released run) as
// a VlaPolicy with `options`: what `muvla eval`, `muvla serve` and muvla.load_policy load.
std::unique_ptr<VlaPolicy> LoadVlaPolicy(const std::string& path, const VlaPolicyOptions& options);

// Fills what a results file records about the policy's checkpoint (checkpoint, config,
// run_config, training_cost, eval_mode and chunk; condition from the run's name unless set):
// `muvla eval --checkpoint` and muvla.evaluate in Python. `path` is the checkpoint as given.
void DescribeCheckpoint(const VlaPolicy& policy, const std::string& path, BenchmarkConfig* config);

// What a results file records about a checkpoint (eval/benchmark.h):
//   {"path": as given, "dir": the resolved checkpoint dir, "step", "weights_sha256"}.
nlohmann::json CheckpointJson(const train::LoadedCheckpoint& checkpoint, const std::string& path);
// The checkpoint's resolved config.json as JSON.
nlohmann::json CheckpointConfigJson(const train::LoadedCheckpoint& checkpoint);
// The training run's run_config.json (written by `muvla train` into the run directory, the
// checkpoint's parent; beside the weights in a released run), or null when there is none.
nlohmann::json CheckpointRunConfigJson(const train::LoadedCheckpoint& checkpoint);
// The training run's cost.json (wall time, peak memory, samples: cli/train_runner.h), or null.
nlohmann::json CheckpointTrainingCostJson(const train::LoadedCheckpoint& checkpoint);

}  // namespace muvla::eval
