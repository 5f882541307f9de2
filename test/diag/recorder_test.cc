// The diagnostics' instrument against obvious references: recorded rollouts equal plain ones,
// each intervention does exactly what it says to the memory read, the token groups match the
// model's own attention mask, attention rollout against a loop, and the small helpers.
#include <cmath>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "../common/temp_dir.h"
#include "../common/tiny_checkpoint.h"
#include "core/error.h"
#include "diag/attention.h"
#include "diag/diagnose.h"
#include "diag/recorder.h"
#include "eval/rollout.h"
#include "eval/vla_policy.h"

namespace muvla::diag {
namespace {

constexpr const char* kTask = "DelayedCue3-v0";

std::shared_ptr<train::LoadedCheckpoint> Tiny(int memory_tokens = 2) {
  static std::map<int, std::shared_ptr<train::LoadedCheckpoint>> cache;
  auto& ck = cache[memory_tokens];
  if (!ck) {
    torch::manual_seed(0);
    ck = TinyCheckpoint(testing::ScratchDir("diag_tiny" + std::to_string(memory_tokens)), memory_tokens);
  }
  return ck;
}

std::vector<EpisodeTrace> Record(eval::VlaPolicy* policy, Intervention iv, int episodes = 6,
                                 int num_envs = 3, std::vector<torch::Tensor> donors = {}) {
  eval::RolloutConfig rc;
  rc.task = kTask;
  rc.num_envs = num_envs;
  rc.env_threads = 1;
  DiagOptions o;
  o.intervention = iv;
  o.record_memory = true;
  o.donor_memory = std::move(donors);
  return RunRecorded(rc, policy, o, eval::BenchmarkSeeds(episodes));
}

double MaxAbs(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

TEST(RecorderTest, NoInterventionRecordsThePlainRollout) {
  eval::VlaPolicy policy(Tiny(), {});
  auto traces = Record(&policy, Intervention::kNone);
  eval::RolloutConfig rc;
  rc.task = kTask;
  rc.num_envs = 3;
  rc.env_threads = 1;
  const auto plain = eval::RunEpisodes(rc, &policy, eval::BenchmarkSeeds(6));
  ASSERT_EQ(traces.size(), plain.size());
  const torch::Tensor init = policy.checkpoint().model->InitialMemory(1)[0];
  for (size_t i = 0; i < plain.size(); ++i) {
    EXPECT_EQ(traces[i].record.seed, plain[i].seed);
    EXPECT_EQ(traces[i].record.length, plain[i].length);
    EXPECT_DOUBLE_EQ(traces[i].record.episode_return, plain[i].episode_return) << i;
    ASSERT_EQ(int(traces[i].steps.size()), plain[i].length);
    EXPECT_EQ(MaxAbs(traces[i].steps[0].memory_in, init), 0.0) << "step 0 reads M_init";
    for (size_t t = 0; t < traces[i].steps.size(); ++t) {
      EXPECT_EQ(traces[i].steps[t].t, int(t));
      if (t > 0) {  // what a step reads is what the previous step wrote
        EXPECT_EQ(MaxAbs(traces[i].steps[t].memory_in, traces[i].steps[t - 1].memory_out), 0.0);
      }
    }
  }
}

TEST(RecorderTest, EachInterventionChangesTheMemoryReadAsDocumented) {
  eval::VlaPolicy policy(Tiny(), {});
  const auto clean = Record(&policy, Intervention::kNone);
  // zero: every read is 0
  for (const auto& e : Record(&policy, Intervention::kZero))
    for (const auto& s : e.steps) EXPECT_EQ(s.memory_in.abs().max().item<double>(), 0.0);
  // freeze_first: from step 1 on, the read is M_1, the first step's write
  for (const auto& e : Record(&policy, Intervention::kFreezeFirst))
    for (size_t t = 1; t < e.steps.size(); ++t)
      EXPECT_EQ(MaxAbs(e.steps[t].memory_in, e.steps[0].memory_out), 0.0) << t;
  // noise: standardised by the per-token mean and spread of the memory it replaced (the
  // previous write of the same run), the read is ~N(0, 1); reproducible; not the clean read
  const auto noisy = Record(&policy, Intervention::kNoise);
  const auto again = Record(&policy, Intervention::kNoise);
  std::vector<torch::Tensor> z;
  for (size_t i = 0; i < noisy.size(); ++i)
    for (size_t t = 0; t < noisy[i].steps.size(); ++t) {
      EXPECT_EQ(MaxAbs(noisy[i].steps[t].memory_in, again[i].steps[t].memory_in), 0.0);
      const torch::Tensor replaced =
          t == 0 ? clean[i].steps[0].memory_in : noisy[i].steps[t - 1].memory_out;
      z.push_back((noisy[i].steps[t].memory_in - replaced.mean(1, true)) /
                  replaced.std(1, true, true));
      EXPECT_GT(MaxAbs(noisy[i].steps[t].memory_in, replaced), 1e-3);
    }
  const torch::Tensor all = torch::cat(z).flatten();
  EXPECT_NEAR(all.mean().item<double>(), 0.0, 0.1) << all.numel() << " values";
  EXPECT_NEAR(all.std().item<double>(), 1.0, 0.1);
  // swap: exactly at the first "act" step the read is the donor's, and only there
  std::vector<torch::Tensor> donors;
  for (size_t i = 0; i < clean.size(); ++i) donors.push_back(torch::full_like(clean[0].steps[0].memory_in, double(i + 1)));
  donors[2] = torch::Tensor();  // no donor: unchanged
  const auto swapped = Record(&policy, Intervention::kSwap, 6, 3, donors);
  for (size_t i = 0; i < swapped.size(); ++i) {
    int swaps = 0;
    for (size_t t = 0; t < swapped[i].steps.size(); ++t) {
      const StepTrace& s = swapped[i].steps[t];
      const bool first_act = s.phase == "act" && swapped[i].steps[t - 1].phase != "act";
      EXPECT_EQ(s.swapped, first_act && i != 2) << i << " t " << t;
      if (s.swapped) {
        ++swaps;
        EXPECT_EQ(MaxAbs(s.memory_in, donors[i]), 0.0);
      } else if (t > 0) {
        EXPECT_EQ(MaxAbs(s.memory_in, swapped[i].steps[t - 1].memory_out), 0.0);
      }
    }
    EXPECT_EQ(swaps, i == 2 ? 0 : 1) << i;
  }
}

TEST(RecorderTest, WithoutMemoryEveryInterventionIsTheIdentity) {
  eval::VlaPolicy policy(Tiny(0), {});
  const auto clean = Record(&policy, Intervention::kNone);
  for (Intervention iv : {Intervention::kNoise, Intervention::kFreezeFirst, Intervention::kZero}) {
    const auto other = Record(&policy, iv);
    for (size_t i = 0; i < clean.size(); ++i)
      EXPECT_DOUBLE_EQ(other[i].record.episode_return, clean[i].record.episode_return)
          << InterventionName(iv) << " episode " << i;
  }
}

TEST(RecorderTest, InterventionNames) {
  for (Intervention iv : {Intervention::kNone, Intervention::kNoise, Intervention::kFreezeFirst,
                          Intervention::kZero, Intervention::kSwap})
    EXPECT_EQ(InterventionFromName(InterventionName(iv)), iv);
  EXPECT_THROW(InterventionFromName("scramble"), core::Error);
}

// The token groups against the model's own mask: context rows never see the ACTION columns
// (the memory-action guard) and no row sees PAD; the MEM group sits at memory_offset().
TEST(AttentionTest, TokenGroupsMatchTheModelsMask) {
  auto ck = Tiny();
  model::VlaImpl& m = *ck->model;
  m.KeepAttention(true);
  const model::ModelConfig& c = ck->model_config;
  const int64_t B = 2, S = c.image_size;
  model::VlaInput in;
  in.images = torch::rand({B, c.num_images(), 3, S, S});
  in.proprio = torch::randn({B, c.proprio_dim});
  in.text = torch::full({B, 5}, 3, torch::kLong);
  in.text_len = torch::tensor({5, 2}, torch::kLong);  // the second sample has 3 pads
  in.memory = m.InitialMemory(B);
  torch::NoGradGuard g;
  m.forward(in);
  const auto att = m.LastAttention();
  m.KeepAttention(false);
  ASSERT_EQ(int(att.size()), c.layers);
  for (int64_t b = 0; b < B; ++b) {
    const int64_t L = att[0].size(-1);
    const std::vector<int> groups = TokenGroups(c, in.text_len[b].item<int64_t>(), L);
    EXPECT_EQ(groups[size_t(m.memory_offset())], kMemory);
    EXPECT_EQ(std::count(groups.begin(), groups.end(), int(kMemory)), c.memory_tokens);
    EXPECT_EQ(std::count(groups.begin(), groups.end(), int(kAction)), c.action_tokens() + 1);
    EXPECT_EQ(std::count(groups.begin(), groups.end(), int(kPad)), 5 - in.text_len[b].item<int64_t>());
    double worst = 0;
    for (const torch::Tensor& a : att)
      for (int64_t i = 0; i < L; ++i)
        for (int64_t j = 0; j < L; ++j) {
          const bool blocked = groups[size_t(j)] == kPad ||
                               (groups[size_t(i)] != kAction && groups[size_t(j)] == kAction);
          if (blocked && groups[size_t(i)] != kPad)
            worst = std::max(worst, a[b].select(1, i).select(1, j).abs().max().item<double>());
        }
    EXPECT_EQ(worst, 0.0) << "attention where the mask blocks it (sample " << b << ")";
  }
  EXPECT_THROW(TokenGroups(c, 6, att[0].size(-1)), core::Error);  // does not fit
}

TEST(AttentionTest, RolloutAndSharesAgainstLoops) {
  torch::manual_seed(3);
  const int64_t h = 3, L = 7, layers = 3;
  std::vector<torch::Tensor> att;
  for (int l = 0; l < layers; ++l) att.push_back(torch::softmax(torch::randn({h, L, L}, torch::kFloat64), -1));
  // reference: R = Â_L ⋯ Â_1, Â = 0.5 · mean_h A + 0.5 · I, by loops
  std::vector<std::vector<double>> r(L, std::vector<double>(L, 0.0));
  for (int64_t i = 0; i < L; ++i) r[size_t(i)][size_t(i)] = 1.0;
  for (int l = 0; l < layers; ++l) {
    std::vector<std::vector<double>> hat(L, std::vector<double>(L)), next(L, std::vector<double>(L, 0.0));
    for (int64_t i = 0; i < L; ++i)
      for (int64_t j = 0; j < L; ++j) {
        double mean = 0;
        for (int64_t k = 0; k < h; ++k) mean += att[size_t(l)][k][i][j].item<double>() / h;
        hat[size_t(i)][size_t(j)] = 0.5 * mean + (i == j ? 0.5 : 0.0);
      }
    for (int64_t i = 0; i < L; ++i)
      for (int64_t j = 0; j < L; ++j)
        for (int64_t k = 0; k < L; ++k) next[size_t(i)][size_t(j)] += hat[size_t(i)][size_t(k)] * r[size_t(k)][size_t(j)];
    r = next;
  }
  const torch::Tensor got = AttentionRollout(att);
  double worst = 0;
  for (int64_t i = 0; i < L; ++i)
    for (int64_t j = 0; j < L; ++j) worst = std::max(worst, std::abs(got[i][j].item<double>() - r[size_t(i)][size_t(j)]));
  EXPECT_LT(worst, 1e-12) << "worst rollout error";
  // shares of the action rows (positions 5, 6) per group, against sums over the reference
  const std::vector<int> groups = {kBos, kVis, kVis, kMemory, kText, kAction, kAction};
  const AttentionShares s = ActionAttentionShares(att, groups);
  double want_mem = 0.5 * (r[5][3] + r[6][3]), want_vis = 0.5 * (r[5][1] + r[5][2] + r[6][1] + r[6][2]);
  EXPECT_NEAR(s.rollout[kMemory], want_mem, 1e-12);
  EXPECT_NEAR(s.rollout[kVis], want_vis, 1e-12);
  ASSERT_EQ(int(s.raw.size()), layers);
  for (const auto& layer : s.raw) {
    double sum = 0;
    for (double v : layer) sum += v;
    EXPECT_NEAR(sum, 1.0, 1e-12);
  }
  double raw_text = 0;
  for (int64_t k = 0; k < h; ++k) raw_text += 0.5 * (att[1][k][5][4].item<double>() + att[1][k][6][4].item<double>()) / h;
  EXPECT_NEAR(s.raw[1][kText], raw_text, 1e-12);
}

TEST(DiagHelpersTest, CosineWilsonChosen) {
  const torch::Tensor a = torch::tensor({1.0, 0.0}), b = torch::tensor({0.0, 2.0});
  EXPECT_NEAR(CosineDistance(a, a * 3), 0.0, 1e-12);
  EXPECT_NEAR(CosineDistance(a, b), 1.0, 1e-12);
  EXPECT_NEAR(CosineDistance(a, -a), 2.0, 1e-12);
  EXPECT_EQ(CosineDistance(torch::zeros({2}), torch::zeros({2})), 0.0);
  // Wilson 95 %: 0 of 12 -> [0, 0.2425]; 5 of 10 -> [0.2366, 0.7634]
  auto [lo0, hi0] = WilsonInterval(0, 12);
  EXPECT_NEAR(lo0, 0.0, 1e-4);
  EXPECT_NEAR(hi0, 0.2425, 1e-4);
  auto [lo5, hi5] = WilsonInterval(5, 10);
  EXPECT_NEAR(lo5, 0.2366, 1e-4);
  EXPECT_NEAR(hi5, 0.7634, 1e-4);
  // the candidate the TCP came closest to during "act" (cue-phase positions do not count)
  EpisodeTrace e;
  e.record.info = {{"object0_x", 0.0}, {"object0_y", 0.0}, {"object0_z", 0.0},
                   {"object1_x", 1.0}, {"object1_y", 0.0}, {"object1_z", 0.0}};
  StepTrace cue, act;
  cue.phase = "cue";
  cue.tcp = {0.0f, 0.0f, 0.0f};
  act.phase = "act";
  act.tcp = {0.8f, 0.1f, 0.0f};
  e.steps = {cue, act};
  EXPECT_EQ(ChosenCandidate(e), 1);
  e.record.info.clear();
  EXPECT_EQ(ChosenCandidate(e), -1);
}

}  // namespace
}  // namespace muvla::diag
