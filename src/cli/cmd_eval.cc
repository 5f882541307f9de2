// muvla eval --policy expert|random|zero --task NAME [--task ...] --episodes N [--out FILE]
// muvla eval --checkpoint RUN_OR_CKPT [--chunk N] --task NAME ...: a trained VLA (receding
// horizon by default; --chunk N executes N actions open-loop per query).
// success rates under the benchmark protocol (episode i seeded 4242424242 + i, success_once).
// With --out the results JSON is written after every episode and an interrupted run resumes.
#include <cstdio>

#include "cli/commands.h"
#include "eval/benchmark.h"
#include "eval/policies.h"
#include "eval/vla_policy.h"
#include "sim/task_util.h"

namespace muvla::cli {

namespace {

struct EvalArgs {
  std::string policy = "expert";
  std::vector<std::string> tasks;
  int episodes = 50;
  std::string out;
  int num_envs = 1;
  uint64_t policy_seed = 0;
  std::vector<std::string> params;
  bool json = false;
  std::string checkpoint;
  int chunk = 1;
  int threads = 0;
};

void RunEval(const EvalArgs& args) {
  if (args.threads > 0) torch::set_num_threads(args.threads);
  std::unique_ptr<eval::Policy> policy;
  std::string policy_name = args.policy;
  if (!args.checkpoint.empty()) {
    auto ck = std::make_shared<train::LoadedCheckpoint>(train::LoadCheckpoint(args.checkpoint));
    eval::VlaPolicyOptions options;
    options.chunk_exec = args.chunk;
    policy = std::make_unique<eval::VlaPolicy>(ck, options);
    policy_name = ck->dir;
  } else {
    policy = eval::MakeReferencePolicy(args.policy, args.policy_seed);
  }
  eval::BenchmarkConfig config;
  config.tasks = args.tasks;
  config.episodes = args.episodes;
  config.out_path = args.out;
  config.num_envs = args.num_envs;
  config.params = sim::ParseTaskParams(args.params);
  const nlohmann::json doc = eval::RunBenchmark(config, policy.get());
  if (args.json) {
    std::printf("%s\n", doc.dump(2).c_str());
    return;
  }
  std::printf("%-34s %8s %8s %10s\n", "task", "episodes", "SR", "mean len");
  for (const auto& [name, t] : doc["tasks"].items()) {
    std::printf("%-34s %8d %8.3f %10.1f\n", name.c_str(), t["episodes_done"].get<int>(),
                t["success_rate"].get<double>(), t["mean_length"].get<double>());
  }
  std::printf("mean success rate (%s): %.3f\n", policy_name.c_str(),
              doc["mean_success_rate"].get<double>());
}

}  // namespace

void AddEvalCommand(CLI::App& app) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = app.add_subcommand("eval", "Benchmark a policy (reference or trained VLA) on tasks");
  cmd->add_option("--policy", args->policy, "expert | random | zero")->capture_default_str();
  cmd->add_option("--task", args->tasks, "Task id (repeatable)")->required();
  cmd->add_option("--episodes", args->episodes, "Episodes per task")->capture_default_str();
  cmd->add_option("--out", args->out, "Results JSON (written incrementally, resumable)");
  cmd->add_option("--num-envs", args->num_envs, "Environments answered per policy call")
      ->capture_default_str();
  cmd->add_option("--policy-seed", args->policy_seed, "Seed of the random policy")
      ->capture_default_str();
  cmd->add_option("--param", args->params, "Task parameter override key=value (repeatable)");
  cmd->add_flag("--json", args->json, "Print the whole results document");
  cmd->add_option("--checkpoint", args->checkpoint,
                  "Evaluate a trained VLA (checkpoint dir or run dir with 'latest')");
  cmd->add_option("--chunk", args->chunk,
                  "VLA: actions executed per query (1 = receding horizon)")->capture_default_str();
  cmd->add_option("--threads", args->threads, "intra-op threads for the VLA forward");
  cmd->callback([args] { RunEval(*args); });
}

}  // namespace muvla::cli
