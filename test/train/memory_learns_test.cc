// Integration: on the procedural delayed-cue task, a small μVLA with memory (TBPTT) beats the
// memoryless reference (m = 0, same code, same data, same budget) in closed-loop success under
// the benchmark protocol, by a wide margin. About 2.5 minutes on 2 cores.
#include <filesystem>

#include <gtest/gtest.h>

#include "eval/benchmark.h"
#include "eval/vla_policy.h"
#include "synthetic_episodes.h"
#include "train/checkpoint.h"
#include "train/trainer.h"

namespace muvla::train {
namespace {

namespace fs = std::filesystem;

// DelayedCue3 with the cue and empty phases fixed to 1 step each and 16 px images, so the
// task is cheap; the decision (which of 3 squares) still needs the cue seen 2 steps earlier.
const sim::TaskParams kParams = {{"image_size", 16}, {"cue_steps", 1}, {"empty_steps", 1}};

double TrainAndEvaluate(int memory_tokens, int k, const std::string& out) {
  auto pool = data::EpisodePool::FromEpisodes(DelayedCueEpisodes(200, 0, 16, 3, kParams));
  data::NormStats stats = pool->ComputeStats(false, "test");
  model::Tokenizer tok = model::Tokenizer::Build({pool->episodes()[0].instruction}, 64);
  model::ModelConfig mc;
  mc.image_size = 16;
  mc.patch_size = 8;
  mc.vit_width = 32;
  mc.vit_layers = 1;
  mc.vit_heads = 2;
  mc.vit_mlp = 64;
  mc.width = 64;
  mc.layers = 2;
  mc.heads = 4;
  mc.mlp_hidden = 128;
  mc.vocab_size = 64;
  mc.memory_tokens = memory_tokens;
  TrainConfig tc;
  tc.batch = 16;
  tc.tbptt_k = k;
  tc.steps = 1800 / k;  // the same number of batches for every K
  tc.lr = 2e-4f;  // 1e-3 collapses the from-scratch vision features (docs/RESULTS.md)
  tc.warmup_steps = 20;
  tc.augment = false;
  tc.log_every = 1000;
  tc.out = out;
  {
    Trainer trainer(mc, tc, pool, stats, tok);
    trainer.Run();
  }
  auto ck = std::make_shared<LoadedCheckpoint>(LoadCheckpoint(out));
  eval::VlaPolicy policy(ck, {});
  eval::BenchmarkConfig bc;
  bc.tasks = {"DelayedCue3-v0"};
  bc.episodes = 60;
  bc.params = kParams;
  bc.num_envs = 12;
  bc.progress = false;
  nlohmann::json doc = eval::RunBenchmark(bc, &policy);
  fs::remove_all(out);
  return doc["mean_success_rate"].get<double>();
}

TEST(MemoryLearns, TbpttBeatsNoMemoryOnDelayedCue) {
  const std::string base = (fs::temp_directory_path() / ("muvla_learns_" + std::to_string(getpid()))).string();
  const double with_memory = TrainAndEvaluate(/*memory_tokens=*/4, /*k=*/3, base + "_m4");
  const double without = TrainAndEvaluate(/*memory_tokens=*/0, /*k=*/1, base + "_m0");
  std::printf("success: memory (m=4, K=3) %.3f, no memory (m=0) %.3f, chance 0.333\n", with_memory,
              without);
  // Measured (1800 batches, lr 2e-4), memory / no memory: 0.60 / 0.10 with libtorch's default
  // threads on the 2-core CI machine, 0.53 / 0.07 with OMP_NUM_THREADS=1, 0.37 / 0.10 with
  // torch::set_num_threads(2) called here (the float sums, hence the episodes, follow the
  // thread settings). At lr 1e-3 (collapsed features) it was 0.38 / 0.33.
  EXPECT_GE(with_memory, 0.35);
  EXPECT_LE(without, 0.35);
  EXPECT_GE(with_memory - without, 0.25);
}

}  // namespace
}  // namespace muvla::train
