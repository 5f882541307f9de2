// Recorded rollouts with interventions on the recurrent state: the instrument of `muvla
// diagnose`.
//
// DiagPolicy wraps a VlaPolicy. Before every query it may replace the memory an environment is
// about to read (the intervention), and after it records what the step read and wrote:
//   none          the policy as evaluated;
//   noise         M_t replaced before every forward by i.i.d. Gaussian noise of the memory's own
//                 scale: per memory token, the mean and standard deviation over its D channels
//                 of the memory it replaces (seeded by the episode's seed and the step);
//   freeze_first  the state locked to M_1, the memory written by the episode's first step;
//   zero          the memory zeroed before every forward;
//   swap          at the episode's swap step (the first step of phase "act" — the reveal of the
//                 cue-recall tasks — or, for tasks without one, the first step whose phase
//                 differs from step 0's) the memory becomes a donor episode's memory at the
//                 donor's own swap step (DiagOptions::donor_memory, from a recorded run), and
//                 evolves normally afterwards.
// With m = 0 every intervention is the identity (there is no memory to change).
// The phase of each step is read from the task (privileged, for the record only: the policy
// never sees it). The episode index of an environment is the order of BeginEpisode calls,
// which eval::RunEpisodes makes the seed order (eval/rollout.h); RecordStep checks it.
#pragma once

#include <array>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "diag/attention.h"
#include "eval/rollout.h"
#include "eval/vla_policy.h"

namespace muvla::diag {

enum class Intervention { kNone, kNoise, kFreezeFirst, kZero, kSwap };
const char* InterventionName(Intervention intervention);
Intervention InterventionFromName(const std::string& name);  // throws listing the names

struct DiagOptions {
  Intervention intervention = Intervention::kNone;
  std::vector<uint64_t> seeds;        // the run's seed list (episode i = seeds[i])
  bool record_memory = false;         // keep every step's read and written memory
  bool record_attention = false;      // keep every step's action attention shares
  // kSwap: per episode index, the (m, D) memory it receives at its swap step; an undefined
  // tensor leaves that episode unchanged (no donor)
  std::vector<torch::Tensor> donor_memory;
};

struct StepTrace {
  int t = 0;
  std::string phase;
  torch::Tensor memory_in;    // (m, D) what the step read (after the intervention)
  torch::Tensor memory_out;   // (m, D) what it wrote
  AttentionShares attention;  // with record_attention
  bool swapped = false;       // kSwap: the donor's memory was put in at this step
  std::array<float, 3> tcp{};  // the proprio's TCP position at o_t (world frame, m)
};

struct EpisodeTrace {
  eval::EpisodeRecord record;
  std::vector<StepTrace> steps;
};

class DiagPolicy final : public eval::Policy {
 public:
  DiagPolicy(eval::VlaPolicy* inner, DiagOptions options);
  std::string name() const override;
  void Reset(int num_envs) override;
  void BeginEpisode(int env) override;
  std::vector<core::Action> Act(const std::vector<eval::PolicyInput>& inputs) override;

  // Moves the step the last Act recorded for `env` into episode `episode`'s trace (the
  // rollout's StepObserver calls it).
  void RecordStep(int env, int episode);
  void FinishEpisode(const eval::EpisodeRecord& record);
  // Every episode's trace, by index (after the run).
  std::vector<EpisodeTrace> TakeTraces();

 private:
  eval::VlaPolicy* inner_;
  DiagOptions options_;
  int64_t memory_tokens_ = 0;
  int next_episode_ = 0;
  std::vector<int> episode_of_;     // per env
  std::vector<int> step_of_;        // per env: the step index of its next query
  std::vector<bool> swapped_;       // per env: the swap happened in this episode
  std::vector<std::string> first_phase_;  // per env
  std::vector<torch::Tensor> frozen_;  // per env: M_1 (kFreezeFirst)
  std::vector<StepTrace> pending_;  // per env: the step of the last Act
  std::map<int, EpisodeTrace> traces_;
};

// Runs `seeds` of `rollout` through `policy` wrapped in a DiagPolicy with `options` (seeds set
// from the argument) and returns every episode's trace. A non-empty `progress` labels a progress
// line on stderr (episodes, rate, ETA).
std::vector<EpisodeTrace> RunRecorded(const eval::RolloutConfig& rollout, eval::VlaPolicy* policy,
                                      DiagOptions options, const std::vector<uint64_t>& seeds,
                                      const std::string& progress = "");

}  // namespace muvla::diag
