// Eval layer: reference policies, the batched rollout loop, the benchmark protocol (seeds,
// success_once, incremental + resumable results JSON), demonstration collection (filter, cut,
// min length, resume) and contact sheets.
#include <map>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "../common/temp_dir.h"
#include "core/error.h"
#include "core/files.h"
#include "data/episode.h"
#include "eval/benchmark.h"
#include "eval/collect.h"
#include "eval/contact_sheet.h"
#include "eval/policies.h"
#include "eval/rollout.h"
#include "eval/table.h"
#include "sim/task.h"

namespace muvla::eval {
namespace {

const char* kTask = "RememberColor3-VLA-v0";

// A fresh directory, removed when the test binary exits.
std::string TempDir(const std::string& name) { return muvla::testing::ScratchDir("eval_test_" + name); }

TEST(BenchmarkTest, SeedsFollowTheProtocol) {
  const auto seeds = BenchmarkSeeds(100);
  EXPECT_EQ(seeds[0], 4242424242ULL);
  EXPECT_EQ(seeds[99], 4242424341ULL);  // beyond int32, kept as uint64
}

// The validation range: its own seeds, recorded in the file; a resume across ranges is refused,
// as is any other base; the table marks the column.
TEST(BenchmarkTest, ValidationSeedsAreDisjointAndRecorded) {
  const auto val = BenchmarkSeeds(3, kValidationSeedBase);
  EXPECT_EQ(val[0], 3000000000ULL);
  EXPECT_EQ(val[2], 3000000002ULL);
  EXPECT_TRUE(kValidationSeedBase + kReservedSeedSpan <= kEvalSeedBase);
  const std::string out = TempDir("bench_val") + "/results.json";
  ZeroPolicy zero;
  BenchmarkConfig config;
  config.tasks = {"DelayedCue3-v0"};
  config.episodes = 2;
  config.out_path = out;
  config.progress = false;
  config.seed_base = kValidationSeedBase;
  const nlohmann::json doc = RunBenchmark(config, &zero);
  EXPECT_EQ(doc["seed_base"].get<uint64_t>(), 3000000000ULL);
  EXPECT_EQ(doc["tasks"]["DelayedCue3-v0"]["episodes"][1]["seed"].get<uint64_t>(), 3000000001ULL);
  EXPECT_EQ(LoadTableColumn(out).title, "results (validation seeds)");
  config.seed_base = kEvalSeedBase;
  try {
    RunBenchmark(config, &zero);
    FAIL() << "a protocol run resumed a validation file";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("seed_base"), std::string::npos) << e.what();
  }
  config.out_path.clear();
  config.seed_base = 7;
  EXPECT_THROW(RunBenchmark(config, &zero), core::Error);
}

TEST(RolloutTest, BatchedRolloutMatchesSingleEnv) {
  ExpertPolicy expert;
  const std::vector<uint64_t> seeds = {5, 6, 7};
  RolloutConfig one{kTask, {{"render", 0}}, 1};
  RolloutConfig three{kTask, {{"render", 0}}, 3};
  const auto a = RunEpisodes(one, &expert, seeds);
  const auto b = RunEpisodes(three, &expert, seeds);
  ASSERT_EQ(a.size(), 3u);
  ASSERT_EQ(b.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(a[i].seed, seeds[i]);
    EXPECT_EQ(a[i].success_once, b[i].success_once);
    EXPECT_EQ(a[i].first_success, b[i].first_success);
    EXPECT_DOUBLE_EQ(a[i].episode_return, b[i].episode_return);
    EXPECT_EQ(a[i].length, 25);
    EXPECT_TRUE(a[i].success_once);
  }
}

class WrongCountPolicy : public Policy {
 public:
  std::string name() const override { return "wrong"; }
  void Reset(int) override {}
  void BeginEpisode(int) override {}
  std::vector<core::Action> Act(const std::vector<PolicyInput>& in) override {
    return std::vector<core::Action>(in.size() + 1);
  }
};

TEST(RolloutTest, PolicyAnsweringTheWrongCountIsAnError) {
  WrongCountPolicy p;
  EXPECT_THROW(RunEpisodes({kTask, {{"render", 0}}, 1}, &p, {1}), core::Error);
  EXPECT_THROW(MakeReferencePolicy("clever"), core::Error);
}

TEST(RolloutTest, ZeroAndRandomPoliciesRarelySucceed) {
  ZeroPolicy zero;
  RandomPolicy random(1);
  const std::vector<uint64_t> seeds = {1, 2, 3, 4};
  for (Policy* p : std::vector<Policy*>{&zero, &random}) {
    int successes = 0;
    for (const auto& r : RunEpisodes({kTask, {{"render", 0}}, 2}, p, seeds))
      successes += r.success_once;
    EXPECT_LE(successes, 1) << p->name();
  }
}

TEST(BenchmarkTest, WritesIncrementallyAndResumes) {
  const std::string dir = TempDir("bench"), out = dir + "/results.json";
  ExpertPolicy expert;
  BenchmarkConfig config;
  config.tasks = {"remembercolor3-vla-v0"};  // case-insensitive, stored under the canonical id
  config.episodes = 2;
  config.params = {{"render", 0}};
  config.out_path = out;
  config.progress = false;
  const nlohmann::json first = RunBenchmark(config, &expert);
  ASSERT_TRUE(core::FileExists(out));
  EXPECT_EQ(first["tasks"][kTask]["episodes"].size(), 2u);
  EXPECT_EQ(first["tasks"][kTask]["episodes"][1]["seed"].get<uint64_t>(), 4242424243ULL);
  // a resumed run with more episodes only runs the missing ones; the first two are kept
  nlohmann::json edited = nlohmann::json::parse(core::ReadFile(out));
  edited["episodes_per_task"] = 3;
  edited["tasks"][kTask]["episodes"][0]["length"] = 999;  // marker: must survive the resume
  ASSERT_GT(first["tasks"][kTask].value("seconds", 0.0), 0.0) << "no wall time recorded";
  edited["tasks"][kTask]["seconds"] = 1000.0;  // the resumed run adds its own time to it
  core::WriteFileAtomic(out, edited.dump());
  config.episodes = 3;
  config.trace_path = dir + "/steps.csv";
  const nlohmann::json second = RunBenchmark(config, &expert);
  const auto& eps = second["tasks"][kTask]["episodes"];
  ASSERT_EQ(eps.size(), 3u);
  // the trace holds one row per step of the episode this call ran (i = 2), in step order, and
  // the step that succeeded first is marked
  std::vector<std::string> rows;
  {
    std::istringstream in(core::ReadFile(config.trace_path));
    for (std::string line; std::getline(in, line);) rows.push_back(line);
  }
  ASSERT_EQ(int(rows.size()), 1 + eps[2]["length"].get<int>());
  EXPECT_EQ(rows[0].rfind("task,i,seed,t,phase,tcp_x,", 0), 0u) << rows[0];
  int first_success = -1;
  for (size_t r = 1; r < rows.size(); ++r) {
    const std::string prefix = std::string(kTask) + ",2,4242424244," + std::to_string(r - 1) + ",";
    EXPECT_EQ(rows[r].rfind(prefix, 0), 0u) << rows[r];
    if (first_success < 0 && rows[r].substr(rows[r].size() - 2) == ",1") first_success = int(r);
  }
  EXPECT_EQ(first_success, eps[2]["first_success"].get<int>());
  EXPECT_EQ(eps[0]["length"].get<int>(), 999);
  EXPECT_GT(second["tasks"][kTask]["seconds"].get<double>(), 1000.0);
  EXPECT_LT(second["tasks"][kTask]["seconds"].get<double>(), 1100.0);
  EXPECT_EQ(eps[2]["i"].get<int>(), 2);
  EXPECT_EQ(eps[2]["seed"].get<uint64_t>(), 4242424244ULL);
  EXPECT_DOUBLE_EQ(second["tasks"][kTask]["success_rate"].get<double>(), 1.0);
  // each episode records the task's outcome; the task's means average the file's episodes, the
  // kept ones included: the expert always goes to the target
  for (const auto& e : eps) {
    ASSERT_TRUE(e.contains("outcome")) << e.dump();
    EXPECT_EQ(e["outcome"]["chosen_correct"].get<double>(), 1.0);
  }
  edited = nlohmann::json::parse(core::ReadFile(out));
  EXPECT_EQ(edited["tasks"][kTask]["outcome_means"]["chosen_correct"].get<double>(), 1.0);
  EXPECT_LE(edited["tasks"][kTask]["outcome_means"]["target_min_distance"].get<double>(), 0.05);
  // resuming with another policy is refused
  ZeroPolicy zero;
  EXPECT_THROW(RunBenchmark(config, &zero), core::Error);
}

TEST(BenchmarkTest, ResumeAgainstAnotherCheckpointIsRefused) {
  const std::string out = TempDir("bench_ck") + "/results.json";
  ZeroPolicy zero;
  BenchmarkConfig config;
  config.tasks = {"DelayedCue3-v0"};
  config.episodes = 2;
  config.out_path = out;
  config.progress = false;
  config.condition = "muvla-k2";
  config.checkpoint = {
      {"path", "runs/a"}, {"dir", "runs/a/step-10"}, {"step", 10}, {"weights_sha256", "aaaa"}};
  config.config = {{"model", {{"width", 32}}}};
  const nlohmann::json doc = RunBenchmark(config, &zero);
  EXPECT_EQ(doc["condition"], "muvla-k2");
  EXPECT_EQ(doc["checkpoint"]["weights_sha256"], "aaaa");
  EXPECT_EQ(doc["eval_mode"], "receding");
  EXPECT_EQ(doc["config"]["model"]["width"], 32);
  EXPECT_EQ(doc["format_version"], 2);
  // the same checkpoint resumes (nothing left to run)
  EXPECT_NO_THROW(RunBenchmark(config, &zero));
  // another checkpoint (same policy name, other weights) is refused with both hashes named
  config.checkpoint["weights_sha256"] = "bbbb";
  try {
    RunBenchmark(config, &zero);
    FAIL() << "resume against another checkpoint accepted";
  } catch (const core::Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("aaaa"), std::string::npos) << msg;
    EXPECT_NE(msg.find("bbbb"), std::string::npos) << msg;
    EXPECT_NE(msg.find("cannot resume"), std::string::npos) << msg;
  }
  // as is another eval mode, and a reference policy against a checkpoint's file
  config.checkpoint["weights_sha256"] = "aaaa";
  config.eval_mode = "chunk";
  config.chunk = 8;
  EXPECT_THROW(RunBenchmark(config, &zero), core::Error);
  config.eval_mode = "receding";
  config.chunk = 1;
  config.checkpoint = nullptr;
  EXPECT_THROW(RunBenchmark(config, &zero), core::Error);
  EXPECT_TRUE(BenchmarkComplete(out, {"DelayedCue3-v0"}, 2));
  EXPECT_FALSE(BenchmarkComplete(out, {"DelayedCue3-v0"}, 3));
  EXPECT_FALSE(BenchmarkComplete(out, {"DelayedCue5-v0"}, 2));
  // more episodes: refused unless allowed, then only the new ones run
  config.checkpoint = {{"weights_sha256", "aaaa"}, {"dir", "runs/a/step-10"}};
  config.episodes = 3;
  EXPECT_THROW(RunBenchmark(config, &zero), core::Error);
  config.allow_more_episodes = true;
  const nlohmann::json more = RunBenchmark(config, &zero);
  EXPECT_EQ(more["episodes_per_task"], 3);
  EXPECT_EQ(more["tasks"]["DelayedCue3-v0"]["episodes_done"], 3);
  EXPECT_TRUE(BenchmarkComplete(out, {"DelayedCue3-v0"}, 3));
}

TEST(CollectTest, KeepsSuccessfulEpisodesCutAtFirstSuccessAndResumes) {
  const std::string dir = TempDir("collect");
  CollectConfig config;
  config.task = kTask;
  config.episodes = 2;
  config.seed = 100;
  config.out_dir = dir;
  config.progress = false;
  const CollectStats s = CollectDemonstrations(config);
  EXPECT_EQ(s.kept, 2);
  EXPECT_EQ(s.resumed, 0);
  const auto files = core::ListFiles(dir + "/" + kTask, ".safetensors");
  ASSERT_EQ(files.size(), 2u);
  const data::Episode ep = data::ReadEpisode(files[0]);
  EXPECT_EQ(ep.task, kTask);
  EXPECT_TRUE(ep.success_once);
  EXPECT_GE(ep.length(), 10);
  EXPECT_LT(ep.length(), 25);  // cut at the first success
  EXPECT_EQ(ep.camera_names, (std::vector<std::string>{"base", "wrist"}));
  EXPECT_EQ(ep.phases.front(), "cue");
  EXPECT_EQ(ep.phases.back(), "act");
  EXPECT_FLOAT_EQ(ep.rewards.back(), 1.0f);  // the success step is the last one kept
  EXPECT_GT(ep.info.at("cue_steps"), 0);
  // the object tracks of o_t, step by step: the expert replayed on the same seed
  auto replay = sim::MakeTask(kTask, {{"render", 0}});
  replay->Reset(ep.seed);
  ASSERT_TRUE(ep.has_object_tracks());
  ASSERT_EQ(size_t(ep.num_objects), replay->ObjectPlaces().size());
  int visible = 0;
  for (int t = 0; t < ep.length(); ++t) {
    const std::vector<sim::ObjectPlace> places = replay->ObjectPlaces();
    for (int k = 0; k < ep.num_objects; ++k) {
      const size_t i = size_t(t) * ep.num_objects + k;
      EXPECT_EQ(ep.object_visible[i], places[size_t(k)].visible ? 1 : 0) << "t " << t << " k " << k;
      for (int d = 0; d < 3; ++d)
        EXPECT_EQ(ep.object_places[3 * i + d], float(places[size_t(k)].pos[d])) << "t " << t << " k " << k;
      visible += ep.object_visible[i];
    }
    replay->Step(replay->ExpertAction());
  }
  EXPECT_GT(visible, 0);
  // resume: nothing is re-run, and the mean length counts the episodes already on disk
  const CollectStats again = CollectDemonstrations(config);
  EXPECT_EQ(again.kept, 2);
  EXPECT_EQ(again.resumed, 2);
  EXPECT_EQ(again.recollected, 0);
  EXPECT_DOUBLE_EQ(again.mean_length, s.mean_length);
  EXPECT_GT(again.mean_length, 0);
  // a damaged file (truncated; a flipped byte) is collected again with its seed, to the same bytes
  const std::string original = core::ReadFile(files[0]);
  core::WriteFileAtomic(files[0], original.substr(0, original.size() / 2));
  std::string flipped = core::ReadFile(files[1]);
  flipped[flipped.size() - 7] ^= 0x10;
  const std::string original1 = core::ReadFile(files[1]);
  core::WriteFileAtomic(files[1], flipped);
  const CollectStats repaired = CollectDemonstrations(config);
  EXPECT_EQ(repaired.kept, 2);
  EXPECT_EQ(repaired.resumed, 0);
  EXPECT_EQ(repaired.recollected, 2);
  EXPECT_DOUBLE_EQ(repaired.mean_length, s.mean_length);
  EXPECT_TRUE(core::ReadFile(files[0]) == original) << "re-collected episode differs";
  EXPECT_TRUE(core::ReadFile(files[1]) == original1) << "re-collected episode differs";
  // evaluation and validation seeds are refused, also when only the attempts reach them
  for (const uint64_t seed : {kEvalSeedBase, kValidationSeedBase, kValidationSeedBase - 10,
                              kValidationSeedBase + kReservedSeedSpan - 1}) {
    config.seed = seed;
    EXPECT_THROW(CollectDemonstrations(config), core::Error) << "seed " << seed;
  }
}

// --hold N keeps N steps past the first success: the same episode as the cut one, continued
// while the expert comes to rest; another hold in the same directory is refused.
TEST(CollectTest, HoldKeepsTheExpertSettlingAfterTheFirstSuccess) {
  CollectConfig config;
  config.task = kTask;
  config.episodes = 1;
  config.seed = 100;
  config.progress = false;
  const std::string cut_dir = TempDir("collect_cut"), hold_dir = TempDir("collect_hold");
  config.out_dir = cut_dir;
  CollectDemonstrations(config);
  config.hold = 3;
  config.out_dir = hold_dir;
  CollectDemonstrations(config);
  const std::string file = std::string("/") + kTask + "/ep_100.safetensors";
  const data::Episode cut = data::ReadEpisode(cut_dir + file);
  const data::Episode held = data::ReadEpisode(hold_dir + file);
  ASSERT_LE(cut.length() + 3, 25) << "the horizon would cut the hold short";
  ASSERT_EQ(held.length(), cut.length() + 3);
  for (int t = 0; t < cut.length(); ++t) {
    EXPECT_EQ(held.actions[size_t(t)], cut.actions[size_t(t)]) << "step " << t;
  }
  EXPECT_EQ(held.info.at("expert_hold"), 3);
  EXPECT_EQ(cut.info.count("expert_hold"), 0u);
  const auto norm = [](const core::Action& a) {
    double s = 0;
    for (float v : a) s += double(v) * v;
    return std::sqrt(s);
  };
  const double at_success = norm(cut.actions.back()), at_end = norm(held.actions.back());
  EXPECT_LT(at_end, 0.7 * at_success) << "the expert should be settling: |a| " << at_success
                                      << " at the first success, " << at_end << " at the end";
  for (int t = cut.length(); t < held.length(); ++t)
    EXPECT_FLOAT_EQ(held.rewards[size_t(t)], 1.0f) << "step " << t << " should still succeed";
  config.hold = 0;
  EXPECT_THROW(CollectDemonstrations(config), core::Error);  // another hold, same directory
}

TEST(CollectTest, NoisyExpertExecutesNoiseButRecordsTheCleanLabel) {
  // the policy: Act returns the expert's action plus noise, clean() the expert's own action
  auto task = sim::MakeTask(kTask);
  core::Observation obs = task->Reset(7);
  NoisyExpertPolicy noisy(0.3);
  noisy.SeedEpisode(0, 7);
  float worst_label_gap = 0, noise_seen = 0;
  std::vector<core::Proprio> by_hand;
  while (!task->done()) {
    by_hand.push_back(obs.proprio);
    const core::Action expert = task->ExpertAction();
    const core::Action executed = noisy.Act({{0, &obs, task.get()}}).at(0);
    for (int d = 0; d < 7; ++d) {
      worst_label_gap = std::max(worst_label_gap, std::abs(noisy.clean(0)[d] - expert[d]));
      if (d >= 3) {
        EXPECT_EQ(executed[d], expert[d]) << "noise on rotation/gripper dim " << d;
      }
      EXPECT_LE(std::abs(executed[d]), 1.0f);
    }
    float speed = 0;
    for (int d = 0; d < 3; ++d) speed = std::max(speed, std::abs(expert[d]));
    for (int d = 0; d < 3; ++d) {
      noise_seen = std::max(noise_seen, std::abs(executed[d] - expert[d]));
      if (speed == 0) {
        EXPECT_EQ(executed[d], 0.0f) << "noise while the expert holds still";
      }
    }
    obs = task->Step(executed).observation;
  }
  EXPECT_EQ(worst_label_gap, 0.0f);
  EXPECT_GT(noise_seen, 0.1f);
  // through RunEpisodes (which calls Reset first), as the collector runs it: the seeded stream
  std::vector<core::Proprio> rolled;
  noisy.SeedEpisode(0, 7);
  RunEpisodes({kTask, {}, 1}, &noisy, {7},
              [&](int, int, const core::Observation& o, const core::Action&,
                  const sim::StepResult&) {
                rolled.push_back(o.proprio);
              });
  EXPECT_EQ(rolled, by_hand) << "the rollout did not use the episode's noise stream";

  // the collector: deterministic per seed, the rollout leaves the expert's path, labels in range
  std::map<std::string, std::string> dirs;
  auto collect = [&dirs](const std::string& name, double sigma) {
    CollectConfig config;
    config.task = kTask;
    config.episodes = 1;
    config.seed = 100;
    config.out_dir = dirs[name] = TempDir(name);
    config.progress = false;
    config.noise = sigma;
    CollectDemonstrations(config);
    return data::ReadEpisode(core::ListFiles(config.out_dir + "/" + kTask, ".safetensors")[0]);
  };
  const data::Episode clean = collect("clean", 0), a = collect("noisy_a", 0.3),
                      b = collect("noisy_b", 0.3);
  EXPECT_EQ(clean.info.count("expert_noise"), 0u);
  EXPECT_DOUBLE_EQ(a.info.at("expert_noise"), 0.3);
  EXPECT_EQ(a.proprio, b.proprio);
  EXPECT_EQ(a.actions, b.actions);
  const size_t n = size_t(std::min(a.length(), clean.length()));
  EXPECT_FALSE(std::equal(a.proprio.begin(), a.proprio.begin() + n, clean.proprio.begin()));
  for (const core::Action& act : a.actions)
    for (float v : act) EXPECT_LE(std::abs(v), 1.0f);
  // noisy demonstrations are never added to a directory of clean ones (collect.json)
  CollectConfig mixed;
  mixed.task = kTask;
  mixed.episodes = 2;
  mixed.out_dir = dirs.at("clean");
  mixed.progress = false;
  mixed.noise = 0.3;
  try {
    CollectDemonstrations(mixed);
    ADD_FAILURE() << "noisy collection into a clean directory was accepted";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("collected with"), std::string::npos) << e.what();
  }
}

TEST(ContactSheetTest, TilesEveryFrameWithLabels) {
  std::vector<core::Observation> frames(7);
  for (int t = 0; t < 7; ++t) {
    frames[t].step = t;
    frames[t].phase = t < 2 ? "cue" : "act";
    frames[t].cameras = {{"base", core::Image(16, 16)}, {"wrist", core::Image(16, 16)}};
  }
  ContactSheetOptions options;
  options.columns = 3;
  const core::Image sheet = BuildContactSheet(frames, options);
  EXPECT_EQ(sheet.width, 2 + 3 * (16 * 2 + 2 + 2));
  EXPECT_EQ(sheet.height, 2 + 3 * (14 + 16 + 2));
  EXPECT_THROW(BuildContactSheet({}), core::Error);
}

}  // namespace
}  // namespace muvla::eval
