// Reference policies for the benchmark and the demonstration collector:
//   expert  the task's privileged scripted expert (reads the simulator through PolicyInput::task)
//   random  i.i.d. uniform actions in [-1, 1]^7 (deterministic: per-slot Rng re-seeded from a
//           base seed and an episode counter at every BeginEpisode)
//   zero    all-zero actions (the arm holds still, gripper target 0.015 m)
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/rng.h"
#include "eval/policy.h"

namespace muvla::eval {

class ExpertPolicy : public Policy {
 public:
  std::string name() const override { return "expert"; }
  void Reset(int num_envs) override {}
  void BeginEpisode(int env) override {}
  // Each input must carry its task (privileged access); Error otherwise.
  std::vector<core::Action> Act(const std::vector<PolicyInput>& inputs) override;
};

class RandomPolicy : public Policy {
 public:
  explicit RandomPolicy(uint64_t seed = 0) : seed_(seed) {}
  std::string name() const override { return "random"; }
  void Reset(int num_envs) override;
  void BeginEpisode(int env) override;
  std::vector<core::Action> Act(const std::vector<PolicyInput>& inputs) override;

 private:
  uint64_t seed_;
  uint64_t episodes_ = 0;
  std::vector<core::Rng> rngs_;
};

class ZeroPolicy : public Policy {
 public:
  std::string name() const override { return "zero"; }
  void Reset(int num_envs) override {}
  void BeginEpisode(int env) override {}
  std::vector<core::Action> Act(const std::vector<PolicyInput>& inputs) override {
    return std::vector<core::Action>(inputs.size(), core::Action{});
  }
};

// "expert" | "random" | "zero"; anything else -> Error listing the names.
std::unique_ptr<Policy> MakeReferencePolicy(const std::string& name, uint64_t seed = 0);

}  // namespace muvla::eval
