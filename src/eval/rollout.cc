#include "eval/rollout.h"

#include <algorithm>
#include <memory>

#include "core/error.h"

namespace muvla::eval {

std::vector<EpisodeRecord> RunEpisodes(const RolloutConfig& config, Policy* policy,
                                       const std::vector<uint64_t>& seeds,
                                       const StepObserver& on_step,
                                       const EpisodeObserver& on_episode) {
  MUVLA_CHECK(policy != nullptr, "RunEpisodes: no policy");
  MUVLA_CHECK(config.num_envs >= 1, "RunEpisodes: num_envs {} < 1", config.num_envs);
  const int num_envs = std::min<int>(config.num_envs, std::max<size_t>(1, seeds.size()));
  std::vector<EpisodeRecord> records;
  if (seeds.empty()) return records;

  struct Slot {
    std::unique_ptr<sim::Task> task;
    core::Observation obs;
    EpisodeRecord record;
    bool active = false;
  };
  std::vector<Slot> slots(num_envs);
  for (Slot& s : slots) s.task = sim::MakeTask(config.task, config.params);
  policy->Reset(num_envs);

  size_t next = 0;
  auto start = [&](int env) {
    Slot& s = slots[env];
    s.active = false;
    if (next >= seeds.size()) return;
    s.record = EpisodeRecord{};
    s.record.index = int(next);
    s.record.seed = seeds[next++];
    s.obs = s.task->Reset(s.record.seed);
    policy->BeginEpisode(env);
    s.active = true;
  };
  for (int env = 0; env < num_envs; ++env) start(env);

  std::vector<PolicyInput> inputs;
  while (true) {
    inputs.clear();
    for (int env = 0; env < num_envs; ++env) {
      if (slots[env].active) inputs.push_back({env, &slots[env].obs, slots[env].task.get()});
    }
    if (inputs.empty()) break;
    const std::vector<core::Action> actions = policy->Act(inputs);
    MUVLA_CHECK(actions.size() == inputs.size(), "policy '{}' returned {} actions for {} inputs",
                policy->name(), actions.size(), inputs.size());
    for (size_t i = 0; i < inputs.size(); ++i) {
      const int env = inputs[i].env;
      Slot& s = slots[env];
      sim::StepResult r = s.task->Step(actions[i]);
      if (on_step) on_step(env, s.obs, actions[i], r);
      s.record.length = s.task->elapsed_steps();
      s.record.episode_return += r.reward;
      if (r.success && s.record.first_success < 0) s.record.first_success = s.record.length;
      s.obs = std::move(r.observation);
      if (s.task->done()) {
        s.record.success_once = s.task->success_once();
        s.record.info = s.task->episode_info();
        records.push_back(s.record);
        if (on_episode) on_episode(s.record);
        start(env);
      }
    }
  }
  std::sort(records.begin(), records.end(),
            [](const EpisodeRecord& a, const EpisodeRecord& b) { return a.index < b.index; });
  return records;
}

}  // namespace muvla::eval
