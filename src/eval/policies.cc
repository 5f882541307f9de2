#include "eval/policies.h"

#include "core/error.h"
#include "sim/task.h"

namespace muvla::eval {

std::vector<core::Action> ExpertPolicy::Act(const std::vector<PolicyInput>& inputs) {
  std::vector<core::Action> actions;
  actions.reserve(inputs.size());
  for (const PolicyInput& in : inputs) {
    MUVLA_CHECK(in.task != nullptr, "ExpertPolicy: env {} has no task (privileged access)",
                in.env);
    actions.push_back(in.task->ExpertAction());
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
