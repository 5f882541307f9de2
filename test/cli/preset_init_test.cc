// Every preset's init chains load under the strict --init rule (train::InitFrom): a condition's
// model takes the weights of the condition it starts from with no shape mismatch other than
// memory_init and what its own train.init_fresh lists. R3 conditions (model.first_frame) keep
// the whole perception stage: no keypoint or object-head tensor starts fresh.
#include <filesystem>
#include <map>
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "cli/preset.h"
#include "cli/run_config.h"
#include "core/error.h"
#include "model/vla.h"
#include "model/weights.h"
#include "train/loss_terms.h"
#include "train/trainer.h"

namespace muvla::cli {
namespace {

namespace fs = std::filesystem;

// Loader batches a run trains on: steps × window × gradient accumulation, the window being K for
// TBPTT and 1 for EMA.
int64_t Batches(const RunConfig& rc) {
  return rc.train.steps * rc.train.window() * rc.train.grad_accum;
}

// `rc` under `ref`'s file, name and output directory, so that the two compare on what they train.
RunConfig Renamed(RunConfig rc, const RunConfig& ref) {
  rc.source = ref.source;
  rc.name = ref.name;
  rc.train.out = ref.train.out;
  return rc;
}

TEST(Presets, EveryInitChainLoadsUnderTheStrictRule) {
  const std::string presets = std::string(MUVLA_SOURCE_DIR) + "/configs/presets";
  const std::string dir =
      (fs::temp_directory_path() / ("muvla_preset_init_" + std::to_string(getpid()))).string();
  fs::create_directories(dir);
  int pairs = 0, r3 = 0;
  for (const auto& entry : fs::directory_iterator(presets)) {
    if (entry.path().extension() != ".toml") continue;
    PresetRequest request;
    request.preset = entry.path().string();
    const Preset p = LoadPreset(request);
    for (const Condition& c : p.conditions) {
      if (c.init.empty()) continue;
      const Condition* init = FindByName(p.conditions, c.init);
      ASSERT_NE(init, nullptr) << p.name << "/" << c.name;
      const RunConfig from = LoadRunConfig(init->config, TrainOverrides(p, *init, dir));
      const RunConfig to = LoadRunConfig(c.config, TrainOverrides(p, c, dir));
      torch::manual_seed(0);
      model::Vla source(from.model);
      model::SaveModule(*source, dir + "/model.safetensors");
      model::Vla target(to.model);
      std::vector<std::string> fresh;
      try {
        fresh = train::InitFrom(*target, dir, to.train.init_fresh, to.model.lora_rank > 0);
      } catch (const core::Error& e) {
        ADD_FAILURE() << p.name << "/" << c.name << " from " << c.init << ": " << e.what();
        continue;
      }
      ++pairs;
      if (!to.model.first_frame) continue;
      ++r3;
      for (const std::string& f : fresh)
        EXPECT_TRUE(f.rfind("kp_first_id", 0) == 0 || f.rfind("memory_init", 0) == 0 ||
                    f.rfind("head_goal", 0) == 0 || f.rfind("head_cue", 0) == 0)
            << p.name << "/" << c.name << " (R3) loses its perception stage: " << f
            << " starts fresh";
    }
  }
  fs::remove_all(dir);
  EXPECT_GT(pairs, 20) << "the presets hold fewer init chains than expected";
  EXPECT_GT(r3, 0) << "no R3 condition with an init: the R3 check ran on nothing";
}

// `full` (Table 1 at our scale) gives every condition the same data: steps × window × gradient
// accumulation loader batches, the window being K for TBPTT and 1 for EMA.
TEST(Presets, FullGivesEveryConditionTheSameBatches) {
  PresetRequest request;
  request.preset = std::string(MUVLA_SOURCE_DIR) + "/configs/presets/full.toml";
  const Preset p = LoadPreset(request);
  ASSERT_GE(p.conditions.size(), 10u);
  std::map<std::string, int64_t> batches;
  for (const Condition& c : p.conditions) {
    batches[c.name] = Batches(LoadRunConfig(c.config, TrainOverrides(p, c, "/nonexistent")));
  }
  for (const auto& [name, n] : batches)
    EXPECT_EQ(n, batches.begin()->second) << name << " trains on " << n << " batches, "
                                          << batches.begin()->first << " on "
                                          << batches.begin()->second;
}

// The ablation of issue 25 compares RememberColor5 chains at equal data: every evaluated rc5
// policy (stage 2 from the perception run, then its fine-tune) sees the recipe's batches.
// `--threads` overrides the preset's training threads.
TEST(Presets, RecallAblationChainsTrainOnTheSameBatches) {
  PresetRequest request;
  request.preset = std::string(MUVLA_SOURCE_DIR) + "/configs/presets/recall.toml";
  request.threads = 1;
  const Preset p = LoadPreset(request);
  EXPECT_EQ(p.train_threads, 1);
  std::map<std::string, const Condition*> by_name;
  for (const Condition& c : p.conditions) by_name[c.name] = &c;
  auto batches = [&](const Condition& c) {
    return Batches(LoadRunConfig(c.config, TrainOverrides(p, c, "/nonexistent")));
  };
  const int64_t recipe = batches(*by_name.at("rc5-k2-ft")) + batches(*by_name.at("rc5-k2"));
  int chains = 0;
  for (const Condition& c : p.conditions) {
    if (c.name.rfind("rc5-", 0) != 0 || !c.evaluate) continue;
    ASSERT_TRUE(by_name.count(c.init)) << c.name << " starts from '" << c.init << "'";
    const Condition& stage2 = *by_name.at(c.init);
    EXPECT_EQ(stage2.init, "rc5-perception") << c.name;
    EXPECT_EQ(batches(c) + batches(stage2), recipe)
        << c.name << ": " << batches(stage2) << " + " << batches(c) << " batches after perception";
    ++chains;
  }
  EXPECT_GE(chains, 10);
}

// the `claim` preset (scripts/run) is the recall preset's RememberColor5 chains (the recipe, and
// its action-loss-only ablation) with bfloat16 products, and the recipe's chains with other
// training seeds (NAME-seedN: recall's NAME with train.seed = N), and nothing else changed: the
// same run files, overrides, inits and evaluation. Its own label-free runs (rc5-dense-*, the
// next test) are the exception.
TEST(Presets, ClaimIsTheRecallChainInBfloat16) {
  PresetRequest claim_request, recall_request;
  claim_request.preset = std::string(MUVLA_SOURCE_DIR) + "/configs/presets/claim.toml";
  recall_request.preset = std::string(MUVLA_SOURCE_DIR) + "/configs/presets/recall.toml";
  const Preset claim = LoadPreset(claim_request), recall = LoadPreset(recall_request);
  ASSERT_EQ(claim.conditions.size(), 36u);
  const std::regex seeded("-seed([0-9]+)");
  const auto base = [&](const std::string& name) { return std::regex_replace(name, seeded, ""); };
  int seeded_runs = 0;
  for (const Condition& c : claim.conditions) {
    if (c.name.find("-dense-") != std::string::npos) continue;
    const Condition* r = FindByName(recall.conditions, base(c.name));
    ASSERT_NE(r, nullptr) << c.name << " is not in the recall preset";
    EXPECT_EQ(base(c.init), r->init) << c.name;
    EXPECT_EQ(c.evaluate, r->evaluate) << c.name;
    if (c.evaluate) {
      EXPECT_EQ(c.eval_tasks, r->eval_tasks) << c.name;
    }
    RunConfig from_claim = LoadRunConfig(c.config, TrainOverrides(claim, c, "/data"));
    RunConfig from_recall = LoadRunConfig(r->config, TrainOverrides(recall, *r, "/data"));
    EXPECT_EQ(from_claim.model.compute, "bfloat16") << c.name;
    EXPECT_EQ(from_recall.model.compute, "float32") << c.name;
    from_claim.model.compute = from_recall.model.compute;
    std::smatch m;
    if (std::regex_search(c.name, m, seeded)) {
      ++seeded_runs;
      EXPECT_EQ(from_claim.train.seed, std::stoull(m[1])) << c.name;
      EXPECT_NE(from_claim.train.seed, from_recall.train.seed) << c.name;
      EXPECT_EQ(c.init.find("-seed" + m[1].str()) != std::string::npos,
                c.init != "rc5-perception") << c.name << ": a seed's chain mixes seeds";
      from_recall.train.seed = from_claim.train.seed;
    }
    EXPECT_EQ(RunConfigJson(from_claim), RunConfigJson(from_recall)) << c.name;
  }
  EXPECT_EQ(seeded_runs, 16);
  EXPECT_EQ(claim.eval_episodes, 100);
  EXPECT_EQ(claim.collect_tasks, recall.collect_tasks);
  for (const std::string& task : claim.collect_tasks) {
    EXPECT_EQ(claim.collect_episodes.at(task), recall.collect_episodes.at(task)) << task;
  }
  EXPECT_EQ(claim.collect_seed, recall.collect_seed);
  EXPECT_EQ(claim.collect_hold, recall.collect_hold);
  EXPECT_EQ(claim.collect_min_length, recall.collect_min_length);
}

// The label-free runs of the claim preset (issue 25, <task>-dense-*) compare memory against no
// memory on equal terms: on each task every one starts from that task's perception run, sees the
// same number of batches, trains the goal pointer by the hindsight goal alone (the
// demonstration's own end) and has no privileged signal about the answer; they differ only in
// the memory (m, K, the pointer's direct read of it) and the training seed.
TEST(Presets, ClaimDenseHindsightRunsAreLabelFreeAtEqualBatches) {
  PresetRequest request;
  request.preset = std::string(MUVLA_SOURCE_DIR) + "/configs/presets/claim.toml";
  const Preset p = LoadPreset(request);
  std::map<std::string, RunConfig> runs, fine_tunes;
  for (const Condition& c : p.conditions) {
    const size_t dense = c.name.find("-dense-");
    if (dense == std::string::npos) continue;
    EXPECT_TRUE(c.evaluate) << c.name;
    RunConfig rc = LoadRunConfig(c.config, TrainOverrides(p, c, "/data"));
    if (c.name.size() > 3 && c.name.compare(c.name.size() - 3, 3, "-ft") == 0) {
      fine_tunes.emplace(c.name, rc);
      EXPECT_EQ(c.init, c.name.substr(0, c.name.size() - 3)) << c.name;
      continue;
    }
    EXPECT_EQ(c.init, c.name.substr(0, dense) + "-perception") << c.name;
    runs.emplace(c.name, rc);
  }
  ASSERT_EQ(runs.size(), 8u);
  ASSERT_EQ(fine_tunes.size(), 2u);
  // a fine-tune goes on with its init's recipe, only the schedule changes, 12000 batches more
  for (const auto& [name, rc] : fine_tunes) {
    const RunConfig& init = runs.at(name.substr(0, name.size() - 3));
    EXPECT_EQ(Batches(rc), 12000) << name;
    EXPECT_EQ(rc.train.lr, 1e-4f) << name;
    EXPECT_EQ(rc.train.warmup_steps, 0) << name;
    RunConfig same = Renamed(rc, init);
    same.train.lr = init.train.lr;
    same.train.warmup_steps = init.train.warmup_steps;
    EXPECT_EQ(RunConfigJson(same), RunConfigJson(init)) << name;
  }
  for (const auto& [name, rc] : runs) {
    // apart from the memory and the seed, every run is its task's <task>-dense-k8
    const RunConfig& k8 = runs.at(name.substr(0, name.find("-dense-")) + "-dense-k8");
    EXPECT_EQ(Batches(rc), 12000) << name;
    EXPECT_EQ(rc.train.cue_loss_weight, 0.0f) << name;
    EXPECT_EQ(rc.train.goal_loss_weight, 0.0f) << name;
    EXPECT_EQ(rc.train.hindsight_loss_weight, 1.0f) << name;
    EXPECT_EQ(rc.train.goal_steps, "visible") << name;
    EXPECT_TRUE(rc.model.goal_pointer) << name;
    const nlohmann::json signals =
        train::AuxiliarySignals(nlohmann::json::parse(rc.train.ToJson()));
    EXPECT_TRUE(signals.at("answer").empty())
        << name << " trains with a privileged label of the answer: " << signals.dump();
    RunConfig same = Renamed(rc, k8);
    same.model.memory_tokens = k8.model.memory_tokens;
    same.model.goal_reads_memory = k8.model.goal_reads_memory;
    same.train.tbptt_k = k8.train.tbptt_k;
    same.train.steps = k8.train.steps;
    same.train.checkpoint_every = k8.train.checkpoint_every;
    same.train.seed = k8.train.seed;
    EXPECT_EQ(RunConfigJson(same), RunConfigJson(k8)) << name;
  }
  for (const std::string task : {"rc5", "rsc"}) {
    EXPECT_EQ(runs.at(task + "-dense-m0").model.memory_tokens, 0) << task;
    EXPECT_GT(runs.at(task + "-dense-k8").model.memory_tokens, 0) << task;
    EXPECT_EQ(runs.at(task + "-dense-k8").train.tbptt_k, 8) << task;
  }
  EXPECT_EQ(runs.at("rc5-dense-k2").train.tbptt_k, 2);
  EXPECT_TRUE(runs.at("rc5-dense-k8").model.goal_reads_memory);
  EXPECT_FALSE(runs.at("rc5-dense-k8-noread").model.goal_reads_memory);
  EXPECT_EQ(runs.at("rc5-dense-k8-noread").train.tbptt_k, 8);
  EXPECT_EQ(runs.at("rc5-dense-k8-seed43").train.seed, 43u);
  EXPECT_EQ(runs.at("rc5-dense-k8-seed44").train.seed, 44u);
  // the two tasks' recipes differ only in the task and its model size (recall.toml's rsc-*)
  const RunConfig& rc5 = runs.at("rc5-dense-k8");
  RunConfig rsc = Renamed(runs.at("rsc-dense-k8"), rc5);
  EXPECT_EQ(rsc.model.image_size, 128);
  EXPECT_EQ(rsc.model.object_slots, 9);
  rsc.train.data = rc5.train.data;
  rsc.model.image_size = rc5.model.image_size;
  rsc.model.patch_size = rc5.model.patch_size;
  rsc.model.keypoint_stride = rc5.model.keypoint_stride;
  rsc.model.object_slots = rc5.model.object_slots;
  EXPECT_EQ(RunConfigJson(rsc), RunConfigJson(rc5));
}

}  // namespace
}  // namespace muvla::cli
