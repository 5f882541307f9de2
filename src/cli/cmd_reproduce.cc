// muvla reproduce --preset claim|mixture-pilot|full|synthetic|recall|recall-family|table1|FILE.toml --out DIR
//                 [--conditions a,b]
//                 [--steps N] [--episodes N] [--collect-episodes N] [--eval-tasks SPLIT|LIST]
//                 [--set k=v] [--parallel N] [--threads N] [--plan] [--models DIR] [--retrain]
//                 [--reevaluate]
// The paper's pipeline at our scale, in stages, each skipped when already finished:
//   1. collect  scripted-expert demonstrations per task  -> DIR/data/<task>/ep_<seed>.safetensors
//               (resumes per episode; a finished task leaves DIR/stages/collect-<task>.json)
//   2. train    one run per condition, `muvla train --config <config_dir>/<cond>.toml
//               --out DIR/runs/<cond> --resume` in-process (cli/train_runner.h), its [train] data
//               pointed at DIR/data/<task> (each data entry's last path component is the task id;
//               a run file without data trains on every collected task); finished when the
//               latest checkpoint reached train.steps
//   3. eval     per condition -> DIR/results/<cond>.json (the benchmark protocol, resumable)
//   4. table    DIR/table.md and DIR/table.csv from every results file; the Markdown is printed
//               (the paper's 23 rows once a condition covers them, else the evaluated ones);
//               with [table] paper, the paper's value and ours − paper beside each condition
//               the paper has
// Released runs (--models, default models/; cli/release.h): a condition whose run the release
// has, trained with the config and demonstrations the preset asks for now and from the released
// run of its init, is a finished stage: it is neither trained nor collected for, it is evaluated
// from the release's directory, and the release's results.json is taken when it covers the
// evaluation asked for. So a preset whose runs are all released only evaluates what has no
// results, and a chain whose head is released trains only what follows it. --retrain trains
// everything again; --reevaluate evaluates released runs again and says whether the new results
// agree with the released ones.
// One progress line per stage on stdout ("[reproduce 3/8] train muvla-k2 ... done in 12m3s").
//
// Preset file (configs/presets/<name>.toml; paths relative to the preset file):
//   [collect] tasks = ["train"]  episodes = 24  seed = 0  min_length = 10  noise = 0.0 (DART)
//             hold = 0  (steps kept after the first success, `muvla collect --hold`)
//   [collect.episodes_per_task] "RememberColor5-VLA-v0" = 40       (optional, per task)
//   [train]   conditions = [...]  config_dir = ".."  set = ["train.steps=300", ...]  threads = 2
//             parallel = 2  (conditions trained at once, each a `muvla train` child process with
//             threads / parallel intra-op threads and its log in DIR/runs/<cond>.log; one
//             that no other can train beside, as the first run of a chain, gets all threads)
//   [conditions.<name>] set = [...]  chunk = 8  config = "file.toml"  (all optional)
//             init = "<other condition>"  (fine-tune from that run: `--init DIR/runs/<other>`;
//             trained once that run has finished; `--conditions` brings the chain along)
//             eval = false  (train only: a first stage)  eval_tasks = [...]  (default [eval])
//             extends = "<other>"  (its config, init, eval, eval_tasks unless given here, and
//             its set before this one's; <other> a condition or a template [conditions.<other>]
//             table that no list names)
//   [eval]    tasks = ["train"]  episodes = 20  num_envs = 8  env_threads = 0  threads = 0
//   [table]   paper = "../../docs/data/paper/table1.json"  (optional: the paper's values and
//             ours − paper beside each condition it has, eval/paper_table.h)
//   [preset]  task_params = ["cue_steps=2", ...]  (optional; collect and eval both use them)
// Command-line overrides win over the preset; --set applies to every condition's run file.

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>

#include <torch/torch.h>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "cli/preset.h"
#include "cli/release.h"
#include "cli/reproduce_train.h"
#include "cli/run_config.h"
#include "cli/train_runner.h"
#include "core/config.h"
#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "core/process.h"
#include "core/progress.h"
#include "eval/benchmark.h"
#include "eval/rollout.h"
#include "eval/collect.h"
#include "eval/paper_table.h"
#include "eval/splits.h"
#include "eval/table.h"
#include "eval/vla_policy.h"
#include "sim/task_util.h"
#include "train/checkpoint.h"

namespace muvla::cli {

namespace {

namespace fs = std::filesystem;

struct ReproduceArgs {
  PresetRequest preset;
  std::string out;
  int64_t steps = 0;
  bool plan = false;
  std::string models = "models";  // the released runs (cli/release.h)
  bool retrain = false;           // train even what the release has
  bool reevaluate = false;        // evaluate released runs again instead of taking their results
};

// Compares a fresh evaluation with the released results of the same run: "agrees with" when every
// task has the same success rate, else the first task that differs.
std::string CompareWithRelease(const nlohmann::json& doc, const std::string& released) {
  const nlohmann::json rel = core::ReadJsonFile(released);
  for (auto it = rel.at("tasks").begin(); it != rel.at("tasks").end(); ++it) {
    const double want = it.value().at("success_rate").get<double>();
    const double have = doc.at("tasks").contains(it.key())
                            ? doc["tasks"][it.key()].at("success_rate").get<double>()
                            : -1.0;
    if (have != want)
      return fmt::format("DIFFERS from {}: {} {:.3f} now, {:.3f} released", released, it.key(),
                         have, want);
  }
  return "agrees with " + released;
}

// Where each condition's run comes from: its own run directory under DIR/runs, or the release
// (a released run that matches what the preset trains, MatchingRelease). A condition uses the
// release when it matches, its own run has not started, and its init (if any) uses the release
// too: a chain whose head is released trains only what follows it.
std::map<std::string, std::string> ReleasedSources(const Preset& p, const Release& release,
                                                   const std::string& out, bool retrain) {
  std::map<std::string, std::string> released;  // condition -> released run directory
  if (retrain) return released;
  for (const size_t i : TrainingOrder(p.conditions)) {
    const Condition& c = p.conditions[i];
    if (!c.init.empty() && released.count(c.init) == 0) continue;
    if (core::FileExists(out + "/runs/" + c.name + "/latest")) continue;
    std::string why;
    const std::string dir = MatchingRelease(release, p, c, &why);
    if (!dir.empty()) {
      released[c.name] = dir;
    } else if (!why.empty()) {
      std::printf("[reproduce] the released %s/%s is not what the preset trains now (%s): "
                  "training it\n", p.name.c_str(), c.name.c_str(), why.c_str());
    }
  }
  return released;
}

// True when the released results file covers the evaluation the preset asks of `c`: every task
// with the episode count, and the same chunk, mode and task parameters.
bool ReleasedResultsFit(const std::string& path, const Preset& p, const Condition& c) {
  if (!eval::BenchmarkComplete(path, c.eval_tasks, p.eval_episodes)) return false;
  const nlohmann::json doc = core::ReadJsonFile(path);
  return doc.value("chunk", 1) == c.chunk &&
         doc.value("eval_mode", "") == (c.chunk > 1 ? "chunk" : "receding") &&
         doc.value("params", nlohmann::json()) == eval::TaskParamsJson(p.task_params);
}

void RunReproduce(const ReproduceArgs& args) {
  Preset p = LoadPreset(args.preset);
  const std::string out = args.out;
  const Release release = Release::Load(args.models);
  const std::map<std::string, std::string> released =
      ReleasedSources(p, release, out, args.retrain);
  // where a condition's run is: the release, or DIR/runs/<name>
  auto run_dir = [&](const std::string& name) {
    auto it = released.find(name);
    return it != released.end() ? it->second : out + "/runs/" + name;
  };
  {  // collect only what a condition still to train needs
    std::set<std::string> needed;
    for (const Condition& c : p.conditions)
      if (released.count(c.name) == 0)
        for (const std::string& t : TrainTasks(p, c)) needed.insert(t);
    std::vector<std::string> collect;
    for (const std::string& t : p.collect_tasks)
      if (needed.count(t) != 0) collect.push_back(t);
    p.collect_tasks = collect;
  }
  const std::string data_dir = out + "/data", stage_dir = out + "/stages";
  const int evaluated = int(std::count_if(p.conditions.begin(), p.conditions.end(),
                                          [](const Condition& c) { return c.evaluate; }));
  const int stages = int(p.collect_tasks.size() + p.conditions.size()) + evaluated + 1;

  auto count = [](size_t n, const char* what) {
    return fmt::format("{} {}{}", n, what, n == 1 ? "" : "s");
  };
  const std::string from_release =
      released.empty() ? ""
                       : fmt::format(" ({} from the release {})", released.size(), args.models);
  std::printf("reproduce %s -> %s: collect %s, train %s%s, eval %s x %d episodes\n",
              p.source.c_str(), out.c_str(), count(p.collect_tasks.size(), "task").c_str(),
              count(p.conditions.size(), "condition").c_str(), from_release.c_str(),
              count(EvalTasks(p).size(), "task").c_str(), p.eval_episodes);
  if (args.plan) {
    for (const std::string& t : p.collect_tasks)
      std::printf("  collect %s: %d episodes from seed %llu%s%s -> %s/%s\n", t.c_str(),
                  p.collect_episodes.at(t), (unsigned long long)p.collect_seed,
                  p.collect_noise > 0 ? fmt::format(", noise {}", p.collect_noise).c_str() : "",
                  p.collect_hold > 0 ? fmt::format(", hold {}", p.collect_hold).c_str() : "",
                  data_dir.c_str(), t.c_str());
    // in (sequential) training order: a condition after the chain it starts from
    for (const size_t i : TrainingOrder(p.conditions)) {
      const Condition& c = p.conditions[i];
      if (released.count(c.name) != 0) {
        std::printf("  train   %s: from the release %s\n", c.name.c_str(), run_dir(c.name).c_str());
        continue;
      }
      std::printf("  train   %s: muvla train --config %s --out %s/runs/%s --resume", c.name.c_str(),
                  c.config.c_str(), out.c_str(), c.name.c_str());
      if (!c.init.empty()) std::printf(" --init %s", run_dir(c.init).c_str());
      for (const std::string& s : TrainOverrides(p, c, data_dir))
        std::printf(" --set '%s'", s.c_str());
      std::printf("\n");
    }
    if (p.train_parallel > 1)
      std::printf("  (train: %d conditions at a time in child processes, the longest chain first)\n",
                  p.train_parallel);
    for (const Condition& c : p.conditions) {
      if (!c.evaluate) {
        std::printf("  eval    %s: none (eval = false)\n", c.name.c_str());
        continue;
      }
      if (released.count(c.name) != 0 && !args.reevaluate &&
          ReleasedResultsFit(run_dir(c.name) + "/results.json", p, c)) {
        std::printf("  eval    %s: from the release %s/results.json\n", c.name.c_str(),
                    run_dir(c.name).c_str());
        continue;
      }
      std::string tasks;
      for (const std::string& t : c.eval_tasks) tasks += (tasks.empty() ? "" : ",") + t;
      std::printf("  eval    %s: --chunk %d on %s -> %s/results/%s.json\n", c.name.c_str(),
                  c.chunk, tasks.c_str(), out.c_str(), c.name.c_str());
    }
    std::printf("  table   -> %s/table.md, %s/table.csv%s\n", out.c_str(), out.c_str(),
                p.table_paper.empty()
                    ? ""
                    : fmt::format(", the paper's values beside ({} columns of {})",
                                  eval::LoadPaperTable(p.table_paper).columns.size(),
                                  p.table_paper).c_str());
    return;
  }
  core::MakeDirs(stage_dir);
  StageLog log(stages);

  // 1. collect
  for (const std::string& task : p.collect_tasks) {
    const int episodes = p.collect_episodes.at(task);
    log.Begin(fmt::format("collect {} ({} episodes)", task, episodes));
    const std::string marker = stage_dir + "/collect-" + task + ".json";
    const nlohmann::json want = CollectRequest(p, task);
    if (core::FileExists(marker)) {
      const nlohmann::json have = core::ReadJsonFile(marker);
      if (have.value("request", nlohmann::json()) == want) {
        log.End("skipped (finished earlier)");
        continue;
      }
    }
    eval::CollectConfig cc;
    cc.task = task;
    cc.episodes = episodes;
    cc.seed = p.collect_seed;
    cc.out_dir = data_dir;
    cc.min_length = p.collect_min_length;
    cc.noise = p.collect_noise;
    cc.hold = p.collect_hold;
    cc.params = p.task_params;
    const eval::CollectStats s = eval::CollectDemonstrations(cc);
    MUVLA_CHECK(s.kept >= episodes,
                "collect {}: kept only {} of {} episodes after {} attempts "
                "({} failed, {} too short)",
                task, s.kept, episodes, s.attempts, s.failed, s.too_short);
    nlohmann::json done = {{"request", want},          {"kept", s.kept},
                           {"resumed", s.resumed},     {"failed", s.failed},
                           {"too_short", s.too_short}, {"attempts", s.attempts}};
    core::WriteFileAtomic(marker, done.dump(2) + "\n");
    log.End(fmt::format("kept {} ({} already on disk)", s.kept, s.resumed));
  }

  // 2. train: a condition with an init waits for that condition's run
  std::vector<PendingTrain> pending;
  for (const size_t i : TrainingOrder(p.conditions)) {
    const Condition& c = p.conditions[i];
    if (released.count(c.name) != 0) {
      log.Begin("train " + c.name);
      log.End(fmt::format("from the release {} (step {})", run_dir(c.name),
                          TrainedSteps(run_dir(c.name))));
      continue;
    }
    PendingTrain t;
    t.name = c.name;
    t.init = c.init;
    if (!c.init.empty()) t.req.init = run_dir(c.init);
    t.req.config = c.config;
    t.req.out = out + "/runs/" + c.name;
    t.req.resume = true;
    t.req.set = TrainOverrides(p, c, data_dir);
    t.req.threads = p.train_threads;
    const RunConfig rc = LoadRunConfig(t.req.config, t.req.set);
    const int64_t want_steps = rc.train.steps;
    const int64_t have_steps = TrainedSteps(t.req.out);
    t.batches = rc.train.BatchesOf(want_steps - std::max<int64_t>(have_steps, 0));
    if (have_steps >= want_steps) {
      log.Begin("train " + c.name);
      log.End(fmt::format("skipped (checkpoint at step {} of {})", have_steps, want_steps));
      continue;
    }
    pending.push_back(t);
  }
  if (p.train_parallel > 1 && pending.size() > 1) {
    TrainInParallel(pending, p.train_parallel, p.train_threads, out + "/runs", &log);
  } else {
    for (const size_t i : TrainingOrder(pending)) {  // a condition after its init
      log.Begin("train " + pending[i].name);
      const std::string ck = TrainCondition(pending[i].req);
      log.End("checkpoint " + ck);
    }
  }

  // 3. eval
  std::vector<std::string> results;
  for (const Condition& c : p.conditions) {
    if (!c.evaluate) continue;
    log.Begin("eval " + c.name);
    const std::string path = out + "/results/" + c.name + ".json";
    results.push_back(path);
    const std::string source = run_dir(c.name);
    auto ck = std::make_shared<train::LoadedCheckpoint>(train::LoadCheckpoint(source));
    if (core::FileExists(path)) {
      // results of an older checkpoint of this run (trained further since) are set aside
      const nlohmann::json old = core::ReadJsonFile(path);
      const nlohmann::json old_ck = old.value("checkpoint", nlohmann::json());
      const std::string old_sha = old_ck.is_object() ? old_ck.value("weights_sha256", "") : "";
      if (old_sha != ck->weights_sha256) {
        const std::string aside = path + ".stale-" + old_sha.substr(0, 12);
        fs::rename(path, aside);
        std::printf("[reproduce] %s was written by another checkpoint; moved to %s\n", path.c_str(),
                    aside.c_str());
      }
    }
    if (eval::BenchmarkComplete(path, c.eval_tasks, p.eval_episodes)) {
      log.End("skipped (" + path + " is complete)");
      continue;
    }
    const std::string released_results = source + "/results.json";
    const bool release_has_results =
        released.count(c.name) != 0 && ReleasedResultsFit(released_results, p, c);
    if (release_has_results && !core::FileExists(path) && !args.reevaluate) {
      core::MakeDirs(out + "/results");
      core::WriteFileAtomic(path, core::ReadFile(released_results));
      log.End("from the release " + released_results + " -> " + path);
      continue;
    }
    core::MakeDirs(out + "/results");
    torch::set_num_threads(eval::RolloutForwardThreads(p.eval_threads, p.eval_env_threads,
                                                       p.eval_num_envs, true));
    eval::VlaPolicyOptions options;
    options.chunk_exec = c.chunk;
    eval::VlaPolicy policy(ck, options);
    eval::BenchmarkConfig bc;
    bc.tasks = c.eval_tasks;
    bc.episodes = p.eval_episodes;
    bc.params = p.task_params;
    bc.num_envs = p.eval_num_envs;
    bc.env_threads = p.eval_env_threads;
    bc.out_path = path;
    bc.allow_more_episodes = true;  // --episodes raised since: run only the new ones
    bc.checkpoint = eval::CheckpointJson(*ck, source);
    bc.config = eval::CheckpointConfigJson(*ck);
    bc.run_config = eval::CheckpointRunConfigJson(*ck);
    bc.training_cost = eval::CheckpointTrainingCostJson(*ck);
    bc.condition = c.name;
    bc.eval_mode = c.chunk > 1 ? "chunk" : "receding";
    bc.chunk = c.chunk;
    const nlohmann::json doc = eval::RunBenchmark(bc, &policy);
    log.End(fmt::format("mean SR {:.3f} -> {}{}", doc["mean_success_rate"].get<double>(), path,
                        release_has_results
                            ? "; " + CompareWithRelease(doc, released_results)
                            : std::string()));
  }

  // 4. table
  log.Begin("table");
  std::vector<eval::TableColumn> columns;
  for (const std::string& r : results) columns.push_back(eval::LoadTableColumn(r));
  const bool complete = eval::AnyColumnComplete(columns);
  if (!p.table_paper.empty())
    columns = eval::WithPaperColumns(columns, eval::LoadPaperTable(p.table_paper));
  std::vector<eval::TableRow> rows = eval::BuildTable(&columns);
  // the full 23-row layout once a condition covers it; else only the evaluated environments
  if (!complete) rows = eval::MeasuredRows(rows, &columns);
  const std::string md = eval::FormatTableMarkdown(columns, rows);
  core::WriteFileAtomic(out + "/table.md", md);
  core::WriteFileAtomic(out + "/table.csv", eval::FormatTableCsv(columns, rows));
  log.End(out + "/table.md, " + out + "/table.csv");
  std::fwrite(md.data(), 1, md.size(), stdout);
}

}  // namespace

void AddReproduceCommand(CLI::App& app) {
  auto args = std::make_shared<ReproduceArgs>();
  CLI::App* cmd = app.add_subcommand(
      "reproduce", "collect -> train -> eval -> table for a preset, skipping finished stages");
  // the last --preset / --out wins, so `scripts/run --preset synthetic --out DIR` overrides
  cmd->add_option("--preset", args->preset.preset,
                  "a name in configs/presets/ (claim, mixture-pilot, synthetic, recall, "
                  "recall-family, table1, full) or a preset TOML file")
      ->capture_default_str()
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  cmd->add_option("--out", args->out, "Output directory (data/, runs/, results/, table.*)")
      ->required()
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  cmd->add_option("--conditions", args->preset.conditions,
                  "Only these conditions of the preset (comma list)");
  cmd->add_option("--steps", args->steps, "Training steps of every condition (train.steps)")
      ->check(AtLeast(1));
  cmd->add_option("--episodes", args->preset.episodes, "Evaluation episodes per task")
      ->check(AtLeast(1));
  cmd->add_option("--collect-episodes", args->preset.collect_episodes, "Demonstrations per task")
      ->check(AtLeast(1));
  cmd->add_option("--eval-tasks", args->preset.eval_tasks,
                  "Split or comma list of task ids to evaluate");
  cmd->add_option("--set", args->preset.set,
                  "Run-file override for every condition, e.g. --set train.batch=8 (repeatable)");
  cmd->add_option("--parallel", args->preset.parallel,
                  "Conditions trained at once in child processes (train.parallel)")
      ->check(AtLeast(1));
  cmd->add_option("--threads", args->preset.threads,
                  "Intra-op threads of the training stage, shared by the conditions trained at "
                  "once (train.threads; e.g. 1 beside another job on 2 cores)")
      ->check(AtLeast(1));
  cmd->add_option("--models", args->models,
                  "Released runs (a manifest.json folder): a condition whose run is released, "
                  "with the config and data the preset asks for, is not trained again")
      ->capture_default_str();
  cmd->add_flag("--retrain", args->retrain, "Train every condition, even those the release has");
  cmd->add_flag("--reevaluate", args->reevaluate,
                "Evaluate released runs again (and compare with their released results) instead "
                "of taking those results");
  cmd->add_flag("--plan", args->plan, "Print the stages and their commands, run nothing");
  cmd->callback([args] {
    ReproduceArgs a = *args;
    if (a.steps > 0) a.preset.set.push_back(fmt::format("train.steps={}", a.steps));
    RunReproduce(a);
  });
}

}  // namespace muvla::cli
