#include "cli/train_runner.h"

#include <cstdio>

#include <torch/torch.h>

#include "cli/run_config.h"
#include "core/error.h"
#include "core/files.h"
#include "data/dataset.h"
#include "model/tokenizer.h"
#include "train/checkpoint.h"
#include "train/trainer.h"

namespace muvla::cli {

std::string TrainCondition(const TrainRequest& args) {
  RunConfig rc = LoadRunConfig(args.config, args.set);
  if (!args.out.empty()) rc.train.out = args.out;
  if (args.steps > 0) rc.train.steps = args.steps;
  if (!args.init.empty()) rc.train.init = args.init;
  if (args.threads > 0) rc.train.threads = args.threads;
  rc.train.Validate();
  if (rc.train.threads > 0) torch::set_num_threads(rc.train.threads);
  MUVLA_CHECK(!rc.train.data.empty(), "{}: [train] data lists no episode directory", args.config);

  auto pool = data::EpisodePool::Load(rc.train.data);
  data::NormStats stats;
  model::Tokenizer tokenizer;
  const std::string latest = rc.train.out + "/latest";
  const bool resuming = args.resume && core::FileExists(latest);
  if (resuming) {
    // statistics and vocabulary are fixed by the run's first checkpoint
    train::LoadedCheckpoint ck = train::LoadCheckpoint(rc.train.out);
    stats = ck.stats;
    tokenizer = ck.tokenizer;
  } else if (!rc.train.init.empty()) {
    train::LoadedCheckpoint ck = train::LoadCheckpoint(rc.train.init);
    stats = ck.stats;
    tokenizer = ck.tokenizer;
  } else {
    stats = pool->ComputeStats(rc.train.gripper_normalized, "muvla_combined");
    std::vector<std::string> texts;
    for (const auto& ep : pool->episodes()) texts.push_back(ep.instruction);
    tokenizer = model::Tokenizer::Build(texts, rc.model.vocab_size);
  }
  PrintResolvedConfig(rc, pool->episodes().size(), pool->num_steps());
  train::Trainer trainer(rc.model, rc.train, pool, stats, tokenizer);
  if (resuming) trainer.Resume(rc.train.out);
  core::MakeDirs(rc.train.out);
  core::WriteFileAtomic(rc.train.out + "/run_config.json", RunConfigJson(rc));
  trainer.Run();
  const std::string checkpoint = train::ResolveCheckpoint(rc.train.out);
  std::printf("trained %lld steps; checkpoint: %s\n", (long long)trainer.step(),
              checkpoint.c_str());
  return checkpoint;
}

}  // namespace muvla::cli
