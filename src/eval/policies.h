// Reference policies for the benchmark and the demonstration collector:
//   expert  the task's privileged scripted expert (reads the simulator through PolicyInput::task)
//   random  i.i.d. uniform actions in [-1, 1]^7 (deterministic: per-slot Rng re-seeded from a
//           base seed and an episode counter at every BeginEpisode)
//   zero    all-zero actions (the arm holds still, gripper target 0.015 m)
// and, for the demonstration collector, the expert with executed-action noise (DART).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/rng.h"
#include "eval/policy.h"
#include "sim/task.h"

namespace muvla::eval {

class ExpertPolicy : public Policy {
 public:
  std::string name() const override { return "expert"; }
  void Reset(int num_envs) override {}
  void BeginEpisode(int env) override {}
  // Each input must carry its task (privileged access); Error otherwise.
  std::vector<core::Action> Act(const std::vector<PolicyInput>& inputs) override;
};

// The expert executing its action plus s·N(0, sigma²) on the translation dims 0–2 (clipped to
// [-1, 1]), s = max |expert translation| of that step: the noise perturbs the motion, and
// vanishes once the expert holds still, so the static success condition is still reached (a
// fixed sigma keeps the arm jittering and no episode succeeds); clean(env) is the expert's own
// action in the state it was last asked about, the label a DART demonstration records.
// SeedEpisode(env, s) restarts slot env's noise stream at DeriveSeed(s, kNoiseStream), so an
// episode's noise depends on its seed only; Reset keeps the streams (it resizes only).
class NoisyExpertPolicy : public Policy {
 public:
  static constexpr uint64_t kNoiseStream = 0x4441525431ULL;  // "DART1"
  explicit NoisyExpertPolicy(double sigma);
  std::string name() const override { return "expert"; }
  void Reset(int num_envs) override;
  void BeginEpisode(int env) override {}
  void SeedEpisode(int env, uint64_t episode_seed);
  std::vector<core::Action> Act(const std::vector<PolicyInput>& inputs) override;
  const core::Action& clean(int env) const { return clean_.at(env); }
  // The task's object tracks when it was last asked to act for `env` (Task::ObjectPlaces, so of
  // the observation that action answers): what `muvla collect` records beside the label.
  const std::vector<sim::ObjectPlace>& places(int env) const { return places_.at(env); }

 private:
  double sigma_;
  ExpertPolicy expert_;
  std::vector<core::Rng> rngs_;
  std::vector<core::Action> clean_;
  std::vector<std::vector<sim::ObjectPlace>> places_;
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
