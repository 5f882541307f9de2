// Integration (issue 31): instructions are tokenised and reach the policy's actions. A small
// memoryless policy trained on expert demonstrations of two LiberoGoal tasks, whose scenes are
// identical (sim_libero_test) and whose first moves go opposite ways in y (the red cube at
// y ≈ -0.03, the green one at y ≈ +0.07; the arm starts at y ≈ 0), is given one and the same
// first observation of held-out seeds under each task's instruction. Its y actions must follow
// the instruction; with the words swapped for unknown ones (<unk>), the two prompts are the same
// and so must be the actions. About 2 minutes on 2 cores (3000 steps of a tiny model).
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "core/process.h"
#include "data/dataset.h"
#include "eval/collect.h"
#include "eval/vla_policy.h"
#include "sim/task.h"
#include "train/checkpoint.h"
#include "train/trainer.h"
#include "../common/small_model.h"

namespace muvla::eval {
namespace {

namespace fs = std::filesystem;

constexpr const char* kRed = "LiberoGoal0-v0";    // put the red cube in the bowl
constexpr const char* kGreen = "LiberoGoal2-v0";  // put the green cube in the bowl

TEST(InstructionFollowing, GoalSuitePolicyMovesTowardTheCubeItIsToldToFetch) {
  core::ConfigureProcess();
  const fs::path dir =
      fs::temp_directory_path() / ("muvla_instruction_" + std::to_string(getpid()));
  fs::remove_all(dir);
  std::vector<std::string> dirs;
  for (const char* task : {kRed, kGreen}) {
    CollectConfig cc;
    cc.task = task;
    cc.episodes = 24;
    cc.seed = 0;
    cc.out_dir = (dir / "data").string();
    cc.progress = false;
    CollectDemonstrations(cc);
    dirs.push_back((dir / "data" / task).string());
  }
  auto pool = data::EpisodePool::Load(dirs);
  std::vector<std::string> texts;
  for (const auto& ep : pool->episodes()) texts.push_back(ep.instruction);
  const model::Tokenizer tok = model::Tokenizer::Build(texts, 64);
  const model::ModelConfig mc = SmallLearningModel(/*memory_tokens=*/0);
  train::TrainConfig tc;
  tc.batch = 16;
  tc.tbptt_k = 1;
  // 3000 steps: the action read-out ignores the inputs (the mean action for every prompt) for
  // the first ~1500 (at 600 and, with lr 1e-3, at 1500 steps still the same action for both
  // instructions; at 3000: y -0.18 red, +0.50 green)
  tc.steps = 3000;
  tc.lr = 5e-4f;
  tc.warmup_steps = 20;
  tc.augment = false;
  // squared error: L1 sits at the median of these sparse targets (zero at most steps) for
  // thousands of steps (train_config.h; docs/RESULTS.md); measured here, L1 gave ≈ 0 for both
  // instructions after 1000 steps
  tc.loss = "mse";
  tc.log_every = 1000;
  tc.out = (dir / "run").string();
  {
    train::Trainer trainer(mc, tc, pool, pool->ComputeStats(false, "test"), tok);
    trainer.Run();
  }
  auto ck = std::make_shared<train::LoadedCheckpoint>(train::LoadCheckpoint(tc.out));
  VlaPolicy policy(ck, {});
  const std::string red_text = sim::MakeTask(kRed, {{"render", 0}})->instruction();
  const std::string green_text = sim::MakeTask(kGreen, {{"render", 0}})->instruction();
  auto task = sim::MakeTask(kRed);
  double worst = 1e9;
  for (uint64_t seed = 1000; seed < 1006; ++seed) {  // not among the demonstrations' seeds
    const core::Observation o = task->Reset(seed);
    auto act = [&](const std::string& text) {
      core::Observation with = o;  // the same images and state
      with.instruction = text;
      policy.Reset(1);
      return policy.Act({PolicyInput{0, &with, nullptr}})[0];
    };
    const core::Action red = act(red_text), green = act(green_text);
    const double diff = double(green[1]) - double(red[1]);
    std::printf("seed %llu: y action, red %+.3f green %+.3f\n", (unsigned long long)seed, red[1],
                green[1]);
    worst = std::min(worst, diff);
    // the prompts' distinguishing words unknown to the vocabulary: one prompt, one action
    const core::Action a = act("put the mauve cube in the bowl");
    const core::Action b = act("put the teal cube in the bowl");
    for (int i = 0; i < 7; ++i) EXPECT_EQ(a[size_t(i)], b[size_t(i)]) << "dim " << i;
  }
  // the experts' first y actions differ by ≈ 1 action unit (10 cm of y between the cubes)
  EXPECT_GT(worst, 0.3) << "worst green − red y action over the seeds";
  fs::remove_all(dir);
}

}  // namespace
}  // namespace muvla::eval
