// muvla eval --policy expert|random|zero --task NAME [--task ...] --episodes N [--out FILE]:
// success rates under the benchmark protocol (episode i seeded 4242424242 + i, success_once).
// With --out the results JSON is written after every episode and an interrupted run resumes.
#include <cstdio>

#include "cli/commands.h"
#include "eval/benchmark.h"
#include "eval/policies.h"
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
};

void RunEval(const EvalArgs& args) {
  auto policy = eval::MakeReferencePolicy(args.policy, args.policy_seed);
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
  std::printf("mean success rate (%s): %.3f\n", args.policy.c_str(),
              doc["mean_success_rate"].get<double>());
}

}  // namespace

void AddEvalCommand(CLI::App& app) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = app.add_subcommand("eval", "Benchmark a reference policy on tasks");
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
  cmd->callback([args] { RunEval(*args); });
}

}  // namespace muvla::cli
