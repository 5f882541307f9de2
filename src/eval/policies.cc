#include "eval/policies.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "sim/task.h"

namespace muvla::eval {

std::vector<core::Action> ExpertPolicy::Act(const std::vector<PolicyInput>& inputs) {
  std::vector<core::Action> actions;
  actions.reserve(inputs.size());
  for (const PolicyInput& in : inputs) {
    MUVLA_CHECK(in.task != nullptr, "ExpertPolicy: env {} has no task (privileged access)", in.env);
    actions.push_back(in.task->ExpertAction());
  }
  return actions;
}

NoisyExpertPolicy::NoisyExpertPolicy(double sigma) : sigma_(sigma) {
  MUVLA_CHECK(sigma >= 0 && sigma <= 1, "expert noise sigma {} outside [0, 1]", sigma);
  Reset(1);
}

void NoisyExpertPolicy::Reset(int num_envs) {
  MUVLA_CHECK(num_envs >= 1, "NoisyExpertPolicy::Reset: num_envs {} < 1", num_envs);
  // RunEpisodes calls Reset at its start, after the collector's SeedEpisode: the slots' noise
  // streams are kept (a new slot starts at Rng(0) until seeded), only the labels are cleared
  rngs_.resize(size_t(num_envs), core::Rng(0));
  clean_.assign(num_envs, core::Action{});
  places_.assign(num_envs, {});
}

void NoisyExpertPolicy::SeedEpisode(int env, uint64_t episode_seed) {
  rngs_.at(env) = core::Rng(core::DeriveSeed(episode_seed, kNoiseStream));
}

std::vector<core::Action> NoisyExpertPolicy::Act(const std::vector<PolicyInput>& inputs) {
  std::vector<core::Action> actions = expert_.Act(inputs);
  for (size_t i = 0; i < inputs.size(); ++i) {
    const int env = inputs[i].env;
    MUVLA_CHECK(env >= 0 && env < int(clean_.size()), "NoisyExpertPolicy: env {} outside 0..{}",
                env, clean_.size() - 1);
    clean_[env] = actions[i];
    places_[env] = inputs[i].task->ObjectPlaces();
    if (sigma_ == 0) continue;
    float speed = 0;  // the noise scales with the commanded translation: none once settled
    for (int d = 0; d < 3; ++d) speed = std::max(speed, std::abs(actions[i][d]));
    for (int d = 0; d < 3; ++d) {
      const float v = actions[i][d] + speed * float(rngs_[env].Normal(0.0, sigma_));
      actions[i][d] = std::min(1.0f, std::max(-1.0f, v));
    }
  }
  return actions;
}

void RandomPolicy::Reset(int num_envs) {
  MUVLA_CHECK(num_envs >= 1, "RandomPolicy::Reset: num_envs {} < 1", num_envs);
  episodes_ = 0;
  rngs_.assign(num_envs, core::Rng(seed_));
}

void RandomPolicy::BeginEpisode(int env) {
  MUVLA_CHECK(env >= 0 && env < int(rngs_.size()), "RandomPolicy: env {} out of range", env);
  rngs_[env] = core::Rng(core::DeriveSeed(seed_, episodes_++));
}

std::vector<core::Action> RandomPolicy::Act(const std::vector<PolicyInput>& inputs) {
  std::vector<core::Action> actions(inputs.size());
  for (size_t i = 0; i < inputs.size(); ++i) {
    const int env = inputs[i].env;
    MUVLA_CHECK(env >= 0 && env < int(rngs_.size()), "RandomPolicy: env {} out of range", env);
    for (float& a : actions[i]) a = float(rngs_[env].Uniform(-1.0, 1.0));
  }
  return actions;
}

std::unique_ptr<Policy> MakeReferencePolicy(const std::string& name, uint64_t seed) {
  if (name == "expert") return std::make_unique<ExpertPolicy>();
  if (name == "random") return std::make_unique<RandomPolicy>(seed);
  if (name == "zero") return std::make_unique<ZeroPolicy>();
  MUVLA_FAIL("unknown policy '{}'; valid policies: expert, random, zero", name);
}

}  // namespace muvla::eval
