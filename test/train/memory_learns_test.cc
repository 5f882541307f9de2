// Integration: on the procedural delayed-cue task, a small μVLA with memory (TBPTT) beats the
// memoryless reference (m = 0, same code, same data, same budget) in closed-loop success under
// the benchmark protocol, by a wide margin. About 3 minutes on 2 cores (2 × 3600 batches).
#include <filesystem>

#include <gtest/gtest.h>

#include "core/process.h"
#include "eval/benchmark.h"
#include "eval/vla_policy.h"
#include "synthetic_episodes.h"
#include "../common/small_model.h"
#include "train/checkpoint.h"
#include "train/trainer.h"

namespace muvla::train {
namespace {

namespace fs = std::filesystem;

// DelayedCue3 with the cue and empty phases fixed to 1 step each and 16 px images, so the
// task is cheap; the decision (which of 3 squares) still needs the cue seen 2 steps earlier.
// The model is small for speed: one 16 px patch per camera and a chunk of H = 4 (the chunk at
// the cue step still reaches into the act phase, so the cue gets a direct training signal).
const sim::TaskParams kParams = {{"image_size", 16}, {"cue_steps", 1}, {"empty_steps", 1}};

double TrainAndEvaluate(int memory_tokens, int k, const std::string& out) {
  auto pool = data::EpisodePool::FromEpisodes(DelayedCueEpisodes(200, 0, 16, 3, kParams));
  data::NormStats stats = pool->ComputeStats(false, "test");
  model::Tokenizer tok = model::Tokenizer::Build({pool->episodes()[0].instruction}, 64);
  const model::ModelConfig mc = SmallLearningModel(memory_tokens);
  TrainConfig tc;
  tc.batch = 16;
  tc.tbptt_k = k;
  tc.steps = 3600 / k;  // the same number of batches for every K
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
  bc.episodes = 120;  // chance 1/3 ± 0.043
  bc.params = kParams;
  bc.num_envs = 12;
  bc.progress = false;
  nlohmann::json doc = eval::RunBenchmark(bc, &policy);
  fs::remove_all(out);
  return doc["mean_success_rate"].get<double>();
}

TEST(MemoryLearns, TbpttBeatsNoMemoryOnDelayedCue) {
  core::ConfigureProcess();  // as the muvla binary: 1.3-1.5x faster steps (docs/PERFORMANCE.md)
  const std::string base = (fs::temp_directory_path() / ("muvla_learns_" + std::to_string(getpid()))).string();
  const double with_memory = TrainAndEvaluate(/*memory_tokens=*/4, /*k=*/3, base + "_m4");
  const double without = TrainAndEvaluate(/*memory_tokens=*/0, /*k=*/1, base + "_m0");
  std::printf("success: memory (m=4, K=3) %.3f, no memory (m=0) %.3f, chance 0.333\n", with_memory,
              without);
  // Measured 2026-12-17 (3600 batches, lr 2e-4, 120 episodes): memory 1.000, no memory 0.342,
  // with libtorch's default threads and with OMP_NUM_THREADS=1; the same recipe through the CLI
  // with training seeds 1, 2, 3 also gave memory 1.00 (docs/RESULTS.md). m = 0 reaches a square
  // precisely but cannot know which: chance. The earlier recipe (1800 batches, 8 px patches,
  // H = 8) was chaotic: memory 0.25 to 0.83 across machines, thread settings and front ends.
  EXPECT_GE(with_memory, 0.75);
  EXPECT_LE(without, 0.5);  // chance + 3.9 standard deviations: above it, look for a leak
  EXPECT_GE(with_memory - without, 0.35);
}

}  // namespace
}  // namespace muvla::train
