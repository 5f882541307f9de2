// muvla train --config RUN.toml [--out DIR] [--steps N] [--resume | --overwrite] [--init CKPT]
//             [--set k=v]
// Trains one condition: pools the episode directories of [train] data, computes joint q01/q99
// statistics and the vocabulary, runs the TBPTT/EMA loop and writes checkpoints under out.
#include "cli/commands.h"
#include "cli/train_runner.h"

namespace muvla::cli {

namespace {

using TrainArgs = TrainRequest;

void RunTrain(const TrainArgs& args) { TrainCondition(args); }

}  // namespace

void AddTrainCommand(CLI::App& app) {
  auto args = std::make_shared<TrainArgs>();
  CLI::App* cmd = app.add_subcommand("train", "train one condition from a TOML run file");
  cmd->add_option("--config", args->config, "run file (TOML with [model] and [train])")->required();
  cmd->add_option("--out", args->out, "run directory (overrides train.out)");
  cmd->add_option("--steps", args->steps, "optimizer steps (overrides train.steps)")
      ->check(AtLeast(1));
  cmd->add_flag("--resume", args->resume,
                "continue the run in --out from its newest checkpoint (start it if there is none)");
  cmd->add_flag("--overwrite", args->overwrite,
                "replace the run in --out (its checkpoints and logs are deleted first)");
  cmd->add_option("--init", args->init, "fine-tune from this checkpoint (LoRA when model.lora_rank > 0)");
  cmd->add_option("--set", args->set, "override a run-file value, e.g. --set train.tbptt_k=8");
  cmd->add_option("--threads", args->threads, "intra-op threads")
      ->check(AtLeast(0));
  cmd->callback([args] { RunTrain(*args); });
}

}  // namespace muvla::cli
