// The rollout loop: runs episodes of one task with a batched Policy over `num_envs` Task
// instances. The policy is always called on the calling thread (so a VLA batches its forward
// pass and libtorch's thread-local grad mode and intra-op pool are those of the caller); the
// environments are stepped (and reset) on `env_threads` worker threads. Env slot e is always
// stepped by worker e % threads, and no Task is stepped while the policy reads it, so each Task
// instance is owned by one thread at a time (sim/task.h).
//
// Pipelined (the default for num_envs >= 2): the slots form two groups, and the policy answers
// one group while the workers step the other, so the forward and the simulator overlap on
// different cores. A finished episode's successor joins the smaller group. Serial: every running
// slot is answered in one call, then all are stepped.
//
// Everything that orders the run (seed assignment, Policy::BeginEpisode in seed order,
// observers, records) happens on the calling thread in an order fixed by the schedule, never
// by thread timing, so the records and actions are identical for any env_threads, and
// identical to num_envs = 1 (and between pipelined and serial) for policies whose actions do
// not depend on the batch (reference policies; a VLA up to the float rounding of batched
// matrix products).
//
// Protocol: episode i uses seed seeds[i]; success_once is the headline metric; an episode runs
// until Task::done() (horizon, or termination for tasks whose success terminates).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "core/observation.h"
#include "eval/policy.h"
#include "sim/task.h"

namespace muvla::eval {

struct EpisodeRecord {
  int index = 0;             // position in the seed list
  uint64_t seed = 0;
  bool success_once = false;
  int length = 0;            // env steps taken
  int first_success = -1;    // env steps after which success first held (-1: never)
  double episode_return = 0;
  std::map<std::string, double> info;  // Task::episode_info()
  std::map<std::string, double> outcome;  // Task::episode_outcome() at the episode's end
};

// Called for every transition (env slot, the episode's position in the seed list, o_t, a_t,
// result of the step).
using StepObserver = std::function<void(int env, int episode, const core::Observation& obs,
                                        const core::Action& action, const sim::StepResult& r)>;
using EpisodeObserver = std::function<void(const EpisodeRecord& record)>;

struct RolloutConfig {
  std::string task;           // registry id
  sim::TaskParams params;     // task parameter overrides
  int num_envs = 1;
  int env_threads = 0;        // threads stepping the environments; 0: RolloutEnvThreads
  // Overlap the policy with the environments (num_envs >= 2): the slots form two groups, and
  // while the policy answers one group on the calling thread the workers step the other.
  bool pipeline = true;
};

// Whether RunEpisodes pipelines: asked for (RolloutConfig::pipeline) and two slots at least.
inline bool RolloutPipelines(bool pipeline, int num_envs) { return pipeline && num_envs >= 2; }

// The worker threads RunEpisodes uses: env_threads, or when it is 0 the cores (half of them
// when pipelined: the calling thread's forward has the rest), at most num_envs.
int RolloutEnvThreads(int env_threads, int num_envs, bool pipelined);

// The intra-op threads for the policy's forward beside those workers: `requested` when > 0,
// else the cores the workers leave free when it pipelines (RolloutPipelines(pipeline, num_envs);
// at least one), else all cores.
// Oversubscribing the cores (2 intra-op threads beside a stepping worker on 2 cores) costs ~15%.
int RolloutForwardThreads(int requested, int env_threads, int num_envs, bool pipeline);

// Runs one episode per seed (in order of completion when num_envs > 1) and returns the records
// sorted by index. `on_step` / `on_episode` may be empty. Errors from tasks or policies
// propagate (a policy returning the wrong number of actions is an Error; a task error on a
// worker thread is rethrown on the calling thread, the lowest env slot's first). Observers run
// on the calling thread.
std::vector<EpisodeRecord> RunEpisodes(const RolloutConfig& config, Policy* policy,
                                       const std::vector<uint64_t>& seeds,
                                       const StepObserver& on_step = {},
                                       const EpisodeObserver& on_episode = {});

}  // namespace muvla::eval
