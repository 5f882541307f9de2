// muvla collect --task NAME --episodes N --seed S --out DIR: scripted-expert demonstrations,
// filtered and cut as in spec §1.11 (see eval/collect.h), one safetensors file per episode.
#include <cstdio>

#include "cli/commands.h"
#include "eval/collect.h"
#include "sim/task_util.h"

namespace muvla::cli {

namespace {

struct CollectArgs {
  eval::CollectConfig config;
  std::vector<std::string> params;
};

void RunCollect(CollectArgs args) {
  args.config.params = sim::ParseTaskParams(args.params);
  const eval::CollectStats s = eval::CollectDemonstrations(args.config);
  std::printf(
      "collect %s: kept %d (%d already on disk, %d damaged ones collected again), failed %d, "
      "too short %d, attempts %d, mean length %.1f, next seed %llu\n",
      args.config.task.c_str(), s.kept, s.resumed, s.recollected, s.failed, s.too_short,
      s.attempts, s.mean_length,
      static_cast<unsigned long long>(s.next_seed));
}

}  // namespace

void AddCollectCommand(CLI::App& app) {
  auto args = std::make_shared<CollectArgs>();
  eval::CollectConfig& c = args->config;
  CLI::App* cmd = app.add_subcommand("collect", "Record scripted-expert demonstrations");
  cmd->add_option("--task", c.task, "Task id")->required();
  cmd->add_option("--episodes", c.episodes, "Episodes to keep")->capture_default_str()
      ->check(AtLeast(1));
  cmd->add_option("--seed", c.seed, "First seed (seeds s, s+1, ...)")->capture_default_str()
      ->check(AtLeast(0));
  cmd->add_option("--out", c.out_dir, "Output directory (files in DIR/<task>/)")->required();
  cmd->add_option("--min-length", c.min_length, "Drop kept episodes shorter than this")
      ->capture_default_str()
      ->check(AtLeast(0));
  cmd->add_option("--max-attempts", c.max_attempts, "Give up after this many seeds (0 = auto)")
      ->capture_default_str()
      ->check(AtLeast(0));
  cmd->add_option("--noise", c.noise,
                  "DART: σ of Gaussian noise on the executed translation (labels stay clean)")
      ->capture_default_str()
      ->check(AtLeast(0));
  cmd->add_option("--hold", c.hold,
                  "Keep this many steps after the first success (the expert at rest; upstream: 0)")
      ->capture_default_str()
      ->check(AtLeast(0));
  cmd->add_option("--param", args->params, "Task parameter override key=value (repeatable)");
  cmd->callback([args] { RunCollect(*args); });
}

}  // namespace muvla::cli
