// Parallel evaluation is exact: environments stepped on worker threads (num_envs = 8) give the
// same episodes (success, length, first success, return, info), the same action sequences and
// the same observations as one environment stepped sequentially (num_envs = 1) for the
// reference policies on DelayedCue and on a rendering MuJoCo task. For a tiny trained VLA
// checkpoint, threaded stepping equals stepping the same 8 environments on one thread bit for
// bit; against num_envs = 1 the batched forward differs by float rounding only (see the test).
#include <filesystem>
#include <functional>

#include <unistd.h>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "../common/temp_dir.h"
#include "../common/tiny_checkpoint.h"
#include "core/error.h"
#include "core/files.h"
#include "data/dataset.h"
#include "eval/benchmark.h"
#include "eval/policies.h"
#include "eval/rollout.h"
#include "eval/vla_policy.h"
#include "synthetic_episodes.h"
#include "train/checkpoint.h"
#include "train/trainer.h"

namespace muvla::eval {
namespace {

struct Trace {
  std::vector<EpisodeRecord> records;
  std::vector<std::vector<core::Action>> actions;  // per episode index
  std::vector<std::vector<size_t>> frames;         // per episode index: hash of o_t's pixels
};

size_t HashObservation(const core::Observation& obs) {
  size_t h = 1469598103934665603ULL;
  for (const auto& [name, img] : obs.cameras) {
    for (uint8_t p : img.pixels) h = (h ^ p) * 1099511628211ULL;
  }
  for (float v : obs.proprio) h = (h ^ std::hash<float>()(v)) * 1099511628211ULL;
  return h;
}

Trace RunTrace(const std::string& task, const sim::TaskParams& params, Policy* policy,
               const std::vector<uint64_t>& seeds, int num_envs, int env_threads,
               bool pipeline = true) {
  Trace t;
  t.actions.resize(seeds.size());
  t.frames.resize(seeds.size());
  RolloutConfig rc{task, params, num_envs, env_threads, pipeline};
  t.records = RunEpisodes(rc, policy, seeds,
                          [&](int, int episode, const core::Observation& obs, const core::Action& a,
                              const sim::StepResult&) {
                            t.actions[size_t(episode)].push_back(a);
                            t.frames[size_t(episode)].push_back(HashObservation(obs));
                          });
  return t;
}

void ExpectSame(const Trace& a, const Trace& b, const std::string& what) {
  ASSERT_EQ(a.records.size(), b.records.size()) << what;
  for (size_t i = 0; i < a.records.size(); ++i) {
    const EpisodeRecord &x = a.records[i], &y = b.records[i];
    EXPECT_EQ(x.index, y.index) << what << " episode " << i;
    EXPECT_EQ(x.seed, y.seed) << what << " episode " << i;
    EXPECT_EQ(x.success_once, y.success_once) << what << " episode " << i;
    EXPECT_EQ(x.length, y.length) << what << " episode " << i;
    EXPECT_EQ(x.first_success, y.first_success) << what << " episode " << i;
    EXPECT_EQ(x.episode_return, y.episode_return) << what << " episode " << i;
    EXPECT_EQ(x.info, y.info) << what << " episode " << i;
    ASSERT_EQ(a.actions[i].size(), b.actions[i].size()) << what << " episode " << i;
    for (size_t s = 0; s < a.actions[i].size(); ++s)
      EXPECT_EQ(a.actions[i][s], b.actions[i][s]) << what << " episode " << i << " step " << s;
    EXPECT_EQ(a.frames[i], b.frames[i]) << what << " episode " << i << " observations";
  }
}

std::vector<uint64_t> Seeds(int n) {
  std::vector<uint64_t> s;
  for (int i = 0; i < n; ++i) s.push_back(4242424242ULL + uint64_t(i));
  return s;
}

TEST(ParallelRolloutTest, ReferencePoliciesOnDelayedCueMatchSequential) {
  const auto seeds = Seeds(20);
  for (const char* name : {"expert", "random", "zero"}) {
    auto p1 = MakeReferencePolicy(name, 7);
    auto p8 = MakeReferencePolicy(name, 7);
    const Trace seq = RunTrace("DelayedCue3-v0", {}, p1.get(), seeds, 1, 1);
    const Trace par = RunTrace("DelayedCue3-v0", {}, p8.get(), seeds, 8, 8);
    ExpectSame(seq, par, name);
    const Trace odd = RunTrace("DelayedCue3-v0", {}, p8.get(), seeds, 7, 3);  // envs % threads != 0
    ExpectSame(seq, odd, std::string(name) + " 7 envs / 3 threads");
    const Trace serial = RunTrace("DelayedCue3-v0", {}, p8.get(), seeds, 8, 2, false);
    ExpectSame(seq, serial, std::string(name) + " 8 envs serial");
    const Trace one_worker = RunTrace("DelayedCue3-v0", {}, p8.get(), seeds, 5, 1);
    ExpectSame(seq, one_worker, std::string(name) + " 5 envs pipelined on one worker");
  }
}

// The policy's view of the schedule: every query of an env comes after its previous action was
// stepped (o_t advances by one step, from 0 after BeginEpisode), BeginEpisode comes in seed
// order, and pipelined the policy answers at most about half of the slots per call.
TEST(ParallelRolloutTest, PipelinedPolicyCallsFollowTheProtocol) {
  class CheckingPolicy : public Policy {
   public:
    std::string name() const override { return "checking"; }
    void Reset(int num_envs) override { last_step_.assign(size_t(num_envs), -2); }
    void BeginEpisode(int env) override { last_step_[size_t(env)] = -1; ++begun; }
    std::vector<core::Action> Act(const std::vector<PolicyInput>& in) override {
      largest_call = std::max(largest_call, in.size());
      ++calls;
      for (const PolicyInput& p : in) {
        const int step = p.observation->step;
        if (step != last_step_[size_t(p.env)] + 1 || p.task->elapsed_steps() != step)
          ++violations;
        last_step_[size_t(p.env)] = step;
      }
      return std::vector<core::Action>(in.size(), core::Action{});
    }
    std::vector<int> last_step_;
    size_t largest_call = 0;
    int calls = 0, begun = 0, violations = 0;
  };
  for (bool pipeline : {true, false}) {
    CheckingPolicy policy;
    const auto records =
        RunEpisodes({"DelayedCue3-v0", {}, 8, 2, pipeline}, &policy, Seeds(30));
    ASSERT_EQ(records.size(), 30u);
    EXPECT_EQ(policy.begun, 30) << "pipeline " << pipeline;
    EXPECT_EQ(policy.violations, 0) << "pipeline " << pipeline;
    // pipelined, a finished episode's successor joins the smaller group: at most 5 of 8 at once
    if (pipeline) {
      EXPECT_LE(policy.largest_call, 5u);
    } else {
      EXPECT_EQ(policy.largest_call, 8u);
    }
  }
}

TEST(ParallelRolloutTest, MujocoTaskWithRenderingMatchesSequential) {
  // OSMesa contexts are made current by whichever worker steps the task
  const auto seeds = Seeds(4);
  RandomPolicy a(3), b(3);
  const Trace seq = RunTrace("RememberColor3-VLA-v0", {}, &a, seeds, 1, 1);
  const Trace par = RunTrace("RememberColor3-VLA-v0", {}, &b, seeds, 4, 4);
  ExpectSame(seq, par, "RememberColor3 random");
}

TEST(ParallelRolloutTest, TaskErrorsOnWorkersReachTheCaller) {
  class NanPolicy : public Policy {
   public:
    std::string name() const override { return "nan"; }
    void Reset(int) override {}
    void BeginEpisode(int) override {}
    std::vector<core::Action> Act(const std::vector<PolicyInput>& in) override {
      std::vector<core::Action> out(in.size());
      for (auto& a : out) a[0] = std::nanf("");
      return out;
    }
  } nan_policy;
  EXPECT_THROW(RunEpisodes({"DelayedCue3-v0", {}, 4, 4}, &nan_policy, Seeds(4)), core::Error);
}

TEST(ParallelRolloutTest, BenchmarkFileIsIdenticalForAnyNumEnvs) {
  auto run = [](int num_envs, int threads) {
    RandomPolicy p(11);
    BenchmarkConfig c;
    c.tasks = {"DelayedCue3-v0", "DelayedCue5-v0"};
    c.episodes = 12;
    c.num_envs = num_envs;
    c.env_threads = threads;
    c.progress = false;
    nlohmann::json tasks = RunBenchmark(c, &p)["tasks"];
    for (auto& [name, t] : tasks.items()) {  // the wall time is the one field that may differ
      EXPECT_TRUE(t.contains("seconds")) << name;
      t.erase("seconds");
    }
    return tasks;
  };
  EXPECT_EQ(run(1, 1), run(8, 8));
}

TEST(ParallelRolloutTest, TinyVlaMatchesSequential) {
  torch::manual_seed(0);
  const std::string out = muvla::testing::ScratchDir("parallel_vla");
  auto ck = TinyCheckpoint(out);
  const auto seeds = Seeds(8);
  const sim::TaskParams params = {{"image_size", 16}};
  for (int chunk : {1, 4}) {
    VlaPolicy seq_policy(ck, {chunk}), par_policy(ck, {chunk}), one_thread(ck, {chunk});
    const Trace seq = RunTrace("DelayedCue3-v0", params, &seq_policy, seeds, 1, 1);
    const Trace par = RunTrace("DelayedCue3-v0", params, &par_policy, seeds, 8, 8);
    const Trace batched = RunTrace("DelayedCue3-v0", params, &one_thread, seeds, 8, 1);
    const std::string what = "vla chunk " + std::to_string(chunk);
    // exact: the worker threads change nothing
    ExpectSame(batched, par, what + ": 8 envs threaded vs 8 envs on one thread");
    // batch size 1 vs 8: libtorch's CPU kernels round differently for other row counts (also
    // with one intra-op thread), so the recurrent rollouts drift apart at the 1e-6 level and are
    // not compared bit for bit. The first query of every episode sees identical inputs in both
    // runs, so its actions (the first `chunk` steps) must agree to float rounding: this catches
    // any mixing of environments in the batch (memory rows, queues, first frames).
    ASSERT_EQ(seq.records.size(), par.records.size());
    for (size_t i = 0; i < seq.records.size(); ++i) {
      EXPECT_EQ(seq.records[i].seed, par.records[i].seed);
      for (int s = 0; s < chunk; ++s) {
        for (int d = 0; d < core::kActionDim; ++d)
          EXPECT_NEAR(seq.actions[i][size_t(s)][size_t(d)], par.actions[i][size_t(s)][size_t(d)],
                      1e-5)
              << what << " episode " << i << " step " << s << " dim " << d;
      }
    }
  }
  std::filesystem::remove_all(out);
}

}  // namespace
}  // namespace muvla::eval
