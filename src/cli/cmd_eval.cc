// muvla eval --policy expert|random|zero --tasks train|matched|novel|all|libero[-SUITE]|NAME,...
//            --episodes N
//            [--out FILE] [--trace STEPS.csv]
// muvla eval --checkpoint RUN_OR_CKPT [--chunk N] --tasks ...: a trained VLA (receding horizon by
// default; --chunk N executes N actions open-loop per query).
// Success rates under the benchmark protocol (episode i seeded 4242424242 + i, success_once);
// --validation seeds the validation range 3000000000 + i instead (for recipe decisions: the
// file records seed_base, and `muvla release` refuses such results).
// --task NAME is the repeatable single-task form of --tasks. Environments step on worker
// threads (--env-threads) while the policy answers the other half of the --num-envs in one
// batched call (--serial: all of them, then step all).
// With --out the results JSON is written after every episode and an interrupted run resumes
// (refused when the checkpoint's weights, the eval mode, the policy or the episode count differ).
#include <cstdio>

#include <fmt/format.h>

#include "cli/commands.h"
#include "core/error.h"
#include "eval/benchmark.h"
#include "eval/policies.h"
#include "eval/rollout.h"
#include "eval/splits.h"
#include "eval/vla_policy.h"
#include "sim/task_util.h"

namespace muvla::cli {

namespace {

struct EvalArgs {
  std::string policy = "expert";
  std::vector<std::string> tasks;      // --tasks
  std::vector<std::string> task_list;  // --task (repeatable)
  int episodes = 50;
  std::string out;
  std::string trace;
  int num_envs = 1;
  int env_threads = 0;
  bool serial = false;
  uint64_t policy_seed = 0;
  std::vector<std::string> params;
  bool json = false;
  std::string checkpoint;
  std::string condition;
  int chunk = 1;
  bool hard_goal = false;
  int threads = 0;
  bool validation = false;
  std::string compute;
};

void RunEval(const EvalArgs& args) {
  torch::set_num_threads(eval::RolloutForwardThreads(args.threads, args.env_threads,
                                                     args.num_envs, !args.serial));
  eval::BenchmarkConfig config;
  std::vector<std::string> task_args = args.tasks;
  task_args.insert(task_args.end(), args.task_list.begin(), args.task_list.end());
  config.tasks = eval::ResolveTaskList(task_args);
  config.episodes = args.episodes;
  config.seed_base = args.validation ? eval::kValidationSeedBase : eval::kEvalSeedBase;
  config.out_path = args.out;
  config.trace_path = args.trace;
  config.num_envs = args.num_envs;
  config.env_threads = args.env_threads;
  config.pipeline = !args.serial;
  config.params = sim::ParseTaskParams(args.params);
  config.condition = args.condition;

  std::unique_ptr<eval::Policy> policy;
  std::string policy_name = args.policy;
  if (!args.checkpoint.empty()) {
    eval::VlaPolicyOptions options;
    options.chunk_exec = args.chunk;
    options.hard_goal = args.hard_goal;
    options.compute = args.compute;
    auto vla = eval::LoadVlaPolicy(args.checkpoint, options);
    eval::DescribeCheckpoint(*vla, args.checkpoint, &config);
    policy_name = vla->checkpoint().dir;
    policy = std::move(vla);
  } else {
    MUVLA_CHECK(args.chunk == 1, "--chunk {} needs --checkpoint (reference policies act every step)",
                args.chunk);
    MUVLA_CHECK(!args.hard_goal, "--hard-goal needs --checkpoint");
    MUVLA_CHECK(args.compute.empty(), "--compute needs --checkpoint");
    policy = eval::MakeReferencePolicy(args.policy, args.policy_seed);
  }
  const nlohmann::json doc = eval::RunBenchmark(config, policy.get());
  if (args.json) {
    std::printf("%s\n", doc.dump(2).c_str());
    return;
  }
  std::printf("%-34s %8s %8s %10s\n", "task", "episodes", "SR", "mean len");
  for (const std::string& name : config.tasks) {  // in the order asked for (table order)
    const nlohmann::json& t = doc["tasks"][name];
    std::printf("%-34s %8d %8.3f %10.1f\n", name.c_str(), t["episodes_done"].get<int>(),
                t["success_rate"].get<double>(), t["mean_length"].get<double>());
    if (t.contains("outcome_means")) {  // e.g. how often a cue-recall policy chose the target
      std::string line;
      for (const auto& [key, mean] : t["outcome_means"].items())
        line += fmt::format("  {} {:.3f}", key, mean.get<double>());
      std::printf("%-34s%s\n", "  outcome (mean)", line.c_str());
    }
  }
  std::printf("mean success rate (%s): %.3f\n", policy_name.c_str(),
              doc["mean_success_rate"].get<double>());
}

}  // namespace

void AddEvalCommand(CLI::App& app) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = app.add_subcommand("eval", "Benchmark a policy (reference or trained VLA) on tasks");
  cmd->add_option("--policy", args->policy, "expert | random | zero")->capture_default_str();
  CLI::Option* tasks = cmd->add_option(
      "--tasks", args->tasks,
      "Split (train | matched | novel | all), LIBERO-style suite (libero-spatial | "
      "libero-object | libero-goal | libero-long | libero) or comma list of task ids, splits and "
      "suites");
  CLI::Option* task = cmd->add_option("--task", args->task_list, "Task id (repeatable)");
  cmd->add_option("--episodes", args->episodes, "Episodes per task")->capture_default_str()
      ->check(AtLeast(1));
  cmd->add_option("--out", args->out, "Results JSON (written incrementally, resumable)");
  cmd->add_option("--trace", args->trace,
                  "Per-step CSV (proprio, executed action, reward, success) of the episodes run");
  cmd->add_option("--num-envs", args->num_envs, "Environments answered per policy call")
      ->capture_default_str()
      ->check(AtLeast(1));
  cmd->add_option("--env-threads", args->env_threads,
                  "Threads stepping the environments (0 = half the cores, or all with --serial; "
                  "at most num-envs)")
      ->capture_default_str()
      ->check(AtLeast(0));
  cmd->add_flag("--serial", args->serial,
                "Answer all environments in one call, then step them all (default: the policy "
                "answers half of them while the other half steps)");
  cmd->add_option("--policy-seed", args->policy_seed, "Seed of the random policy")
      ->capture_default_str()
      ->check(AtLeast(0));
  cmd->add_option("--param", args->params, "Task parameter override key=value (repeatable)");
  cmd->add_flag("--json", args->json, "Print the whole results document");
  cmd->add_option("--checkpoint", args->checkpoint,
                  "Evaluate a trained VLA (checkpoint dir or run dir with 'latest')");
  cmd->add_option("--condition", args->condition,
                  "Column title for `muvla table` (default: the training run's name)");
  cmd->add_option("--chunk", args->chunk,
                  "VLA: actions executed per query (1 = receding horizon)")->capture_default_str()
      ->check(AtLeast(1));
  cmd->add_flag("--hard-goal", args->hard_goal,
                "Goal pointer: steer to its most likely object, not the softmax blend of places");
  cmd->add_option("--compute", args->compute,
                  "VLA: the dtype of its products, float32 or bfloat16 (mixed precision; default: "
                  "the checkpoint's model.compute)")
      ->check(CLI::IsMember({"float32", "bfloat16"}));
  cmd->add_option("--threads", args->threads,
                  "intra-op threads for the VLA forward (0 = the cores the environment threads "
                  "leave free)")
      ->check(AtLeast(0));
  cmd->add_flag("--validation", args->validation,
                "Seed episode i 3000000000 + i (the validation range, for recipe decisions) "
                "instead of the protocol's 4242424242 + i");
  cmd->callback([args, tasks, task] {
    if (tasks->count() == 0 && task->count() == 0)
      throw CLI::RequiredError("--tasks or --task");
    RunEval(*args);
  });
}

}  // namespace muvla::cli
