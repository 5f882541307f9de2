// muvla train --config RUN.toml [--out DIR] [--steps N] [--resume] [--init CKPT] [--set k=v]
// Trains one condition: pools the episode directories of [train] data, computes joint q01/q99
// statistics and the vocabulary, runs the TBPTT/EMA loop and writes checkpoints under out.
#include <cstdio>

#include <torch/torch.h>

#include "cli/commands.h"
#include "cli/run_config.h"
#include "core/error.h"
#include "core/files.h"
#include "core/log.h"
#include "data/dataset.h"
#include "model/tokenizer.h"
#include "train/checkpoint.h"
#include "train/trainer.h"

namespace muvla::cli {

namespace {

struct TrainArgs {
  std::string config;
  std::string out;
  int64_t steps = 0;
  bool resume = false;
  std::string init;
  std::vector<std::string> set;
  int threads = 0;
};

void RunTrain(const TrainArgs& args) {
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
  std::printf("trained %lld steps; checkpoint: %s\n", (long long)trainer.step(),
              train::ResolveCheckpoint(rc.train.out).c_str());
}

}  // namespace

void AddTrainCommand(CLI::App& app) {
  auto args = std::make_shared<TrainArgs>();
  CLI::App* cmd = app.add_subcommand("train", "train one condition from a TOML run file");
  cmd->add_option("--config", args->config, "run file (TOML with [model] and [train])")->required();
  cmd->add_option("--out", args->out, "run directory (overrides train.out)");
  cmd->add_option("--steps", args->steps, "optimizer steps (overrides train.steps)");
  cmd->add_flag("--resume", args->resume, "continue from <out>/latest if it exists");
  cmd->add_option("--init", args->init, "fine-tune from this checkpoint (LoRA when model.lora_rank > 0)");
  cmd->add_option("--set", args->set, "override a run-file value, e.g. --set train.tbptt_k=8");
  cmd->add_option("--threads", args->threads, "intra-op threads");
  cmd->callback([args] { RunTrain(*args); });
}

}  // namespace muvla::cli
