#include "diag/recorder.h"

#include <cmath>

#include "core/error.h"
#include "core/progress.h"
#include "core/rng.h"
#include "model/inputs.h"

namespace muvla::diag {

namespace {

constexpr const char* kInterventionNames[] = {"none", "noise", "freeze_first", "zero", "swap"};

// The stream of the noise intervention's draws (core::DeriveSeed of the episode's seed).
constexpr uint64_t kNoiseStream = 0x6e6f697365ULL;  // "noise"

// i.i.d. Gaussian noise with, per memory token, the mean and standard deviation over its D
// channels of `memory` (m, D); seeded by `seed`.
torch::Tensor ScaledNoise(const torch::Tensor& memory, uint64_t seed) {
  const int64_t m = memory.size(0), d = memory.size(1);
  torch::Tensor mean = memory.mean(1, true), std = memory.std(1, true, true);
  core::Rng rng(seed);
  std::vector<float> z(size_t(m * d));
  for (float& v : z) v = float(rng.Normal());
  return mean + std * model::TensorFromBuffer(z, {m, d});
}

}  // namespace

const char* InterventionName(Intervention intervention) {
  return kInterventionNames[int(intervention)];
}

Intervention InterventionFromName(const std::string& name) {
  for (int i = 0; i < 5; ++i)
    if (name == kInterventionNames[i]) return Intervention(i);
  MUVLA_FAIL("unknown intervention '{}' (known: none, noise, freeze_first, zero, swap)", name);
}

DiagPolicy::DiagPolicy(eval::VlaPolicy* inner, DiagOptions options)
    : inner_(inner), options_(std::move(options)) {
  memory_tokens_ = inner_->checkpoint().model_config.memory_tokens;
  MUVLA_CHECK(!options_.record_attention || inner_->options().chunk_exec == 1,
              "DiagPolicy: attention is recorded only under receding horizon (chunk 1)");
  MUVLA_CHECK(options_.intervention != Intervention::kSwap ||
                  options_.donor_memory.size() == options_.seeds.size(),
              "DiagPolicy: swap needs one donor memory per episode ({} for {} seeds)",
              options_.donor_memory.size(), options_.seeds.size());
  inner_->model()->KeepAttention(options_.record_attention);
}

std::string DiagPolicy::name() const {
  return inner_->name() + " [" + InterventionName(options_.intervention) + "]";
}

void DiagPolicy::Reset(int num_envs) {
  inner_->Reset(num_envs);
  next_episode_ = 0;
  episode_of_.assign(size_t(num_envs), -1);
  step_of_.assign(size_t(num_envs), 0);
  swapped_.assign(size_t(num_envs), false);
  first_phase_.assign(size_t(num_envs), "");
  frozen_.assign(size_t(num_envs), torch::Tensor());
  pending_.assign(size_t(num_envs), StepTrace{});
  traces_.clear();
}

void DiagPolicy::BeginEpisode(int env) {
  inner_->BeginEpisode(env);
  episode_of_[size_t(env)] = next_episode_++;
  step_of_[size_t(env)] = 0;
  swapped_[size_t(env)] = false;
  first_phase_[size_t(env)].clear();
  frozen_[size_t(env)] = torch::Tensor();
}

std::vector<core::Action> DiagPolicy::Act(const std::vector<eval::PolicyInput>& inputs) {
  torch::NoGradGuard no_grad;
  const bool has_memory = memory_tokens_ > 0;
  std::vector<char> swap_now(inputs.size(), 0);
  for (size_t i = 0; i < inputs.size(); ++i) {
    const eval::PolicyInput& in = inputs[i];
    MUVLA_CHECK(in.task != nullptr, "DiagPolicy: the rollout gave env {} no task", in.env);
    const std::string phase = in.task->phase();
    if (step_of_[size_t(in.env)] == 0) first_phase_[size_t(in.env)] = phase;
    const std::string& first = first_phase_[size_t(in.env)];
    const bool at_swap = first == "cue" || first == "empty" ? phase == "act" : phase != first;
    swap_now[i] = options_.intervention == Intervention::kSwap && !swapped_[size_t(in.env)] &&
                  at_swap;
    StepTrace& s = pending_[size_t(in.env)];
    s = StepTrace{};
    s.t = step_of_[size_t(in.env)];
    s.phase = phase;
    for (int k = 0; k < 3; ++k) s.tcp[size_t(k)] = in.observation->proprio.at(size_t(k));
  }

  if (has_memory && options_.intervention != Intervention::kNone) {
    eval::VlaPolicyState state = inner_->State();
    for (size_t i = 0; i < inputs.size(); ++i) {
      const int env = inputs[i].env;
      const int episode = episode_of_[size_t(env)];
      const int t = step_of_[size_t(env)];
      torch::Tensor m = state.memory[env];
      switch (options_.intervention) {
        case Intervention::kNoise:
          m.copy_(ScaledNoise(m, core::DeriveSeed(options_.seeds.at(size_t(episode)) + uint64_t(t),
                                                  kNoiseStream)));
          break;
        case Intervention::kZero:
          m.zero_();
          break;
        case Intervention::kFreezeFirst:
          if (t >= 1) m.copy_(frozen_[size_t(env)]);
          break;
        case Intervention::kSwap:
          if (swap_now[i]) {
            swapped_[size_t(env)] = true;
            const torch::Tensor& donor = options_.donor_memory.at(size_t(episode));
            if (donor.defined()) {
              MUVLA_CHECK(donor.sizes() == m.sizes(), "DiagPolicy: donor memory {} for a memory {}",
                          c10::str(donor.sizes()), c10::str(m.sizes()));
              m.copy_(donor);
              pending_[size_t(env)].swapped = true;
            }
          }
          break;
        case Intervention::kNone:
          break;
      }
    }
    inner_->SetState(state);
  }

  torch::Tensor before;
  if (options_.record_memory) before = inner_->State().memory;
  std::vector<core::Action> actions = inner_->Act(inputs);

  const bool need_after = options_.record_memory ||
                          (has_memory && options_.intervention == Intervention::kFreezeFirst);
  torch::Tensor after = need_after ? inner_->State().memory : torch::Tensor();
  std::vector<torch::Tensor> attention;
  if (options_.record_attention) attention = inner_->model()->LastAttention();
  const train::LoadedCheckpoint& ck = inner_->checkpoint();
  for (size_t i = 0; i < inputs.size(); ++i) {
    const int env = inputs[i].env;
    StepTrace& s = pending_[size_t(env)];
    if (options_.record_memory) {
      s.memory_in = before[env].clone();
      s.memory_out = after[env].clone();
    }
    if (has_memory && options_.intervention == Intervention::kFreezeFirst &&
        step_of_[size_t(env)] == 0)
      frozen_[size_t(env)] = after[env].clone();
    if (options_.record_attention) {
      const int64_t text_len =
          model::EncodeTexts(ck.tokenizer, {inputs[i].observation->instruction},
                             ck.model_config.max_text_tokens).len[0].item<int64_t>();
      std::vector<torch::Tensor> layers;
      for (const torch::Tensor& a : attention) layers.push_back(a[int64_t(i)]);
      s.attention = ActionAttentionShares(layers, TokenGroups(ck.model_config, text_len,
                                                              layers.at(0).size(-1)));
    }
    ++step_of_[size_t(env)];
  }
  return actions;
}

void DiagPolicy::RecordStep(int env, int episode) {
  MUVLA_CHECK(episode_of_.at(size_t(env)) == episode,
              "DiagPolicy: env {} runs episode {}, the rollout says {} (BeginEpisode order is not "
              "the seed order)", env, episode_of_[size_t(env)], episode);
  traces_[episode].steps.push_back(std::move(pending_[size_t(env)]));
  pending_[size_t(env)] = StepTrace{};
}

void DiagPolicy::FinishEpisode(const eval::EpisodeRecord& record) {
  traces_[record.index].record = record;
}

std::vector<EpisodeTrace> DiagPolicy::TakeTraces() {
  std::vector<EpisodeTrace> out;
  for (auto& [index, trace] : traces_) out.push_back(std::move(trace));
  traces_.clear();
  return out;
}

std::vector<EpisodeTrace> RunRecorded(const eval::RolloutConfig& rollout, eval::VlaPolicy* policy,
                                      DiagOptions options, const std::vector<uint64_t>& seeds,
                                      const std::string& progress) {
  options.seeds = seeds;
  DiagPolicy diag(policy, std::move(options));
  std::unique_ptr<core::Progress> line;
  if (!progress.empty()) line = std::make_unique<core::Progress>(progress, int64_t(seeds.size()));
  int64_t done = 0;
  eval::RunEpisodes(
      rollout, &diag, seeds,
      [&](int env, int episode, const core::Observation&, const core::Action&,
          const sim::StepResult&) { diag.RecordStep(env, episode); },
      [&](const eval::EpisodeRecord& record) {
        diag.FinishEpisode(record);
        if (line) line->Update(++done);
      });
  if (line) line->Finish();
  policy->model()->KeepAttention(false);
  return diag.TakeTraces();
}

}  // namespace muvla::diag
