// Presets of `muvla reproduce` (configs/presets/<name>.toml): what to collect, the conditions
// to train with their run files, overrides and init chains, and what to evaluate. Shared by
// `muvla reproduce` and `muvla release` (which names a released run <preset>/<condition>). The
// file's keys are documented at the top of cmd_reproduce.cc.
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "sim/task.h"

namespace muvla::cli {

// What the command line changes in a preset (0 / empty: the preset's own value).
struct PresetRequest {
  std::string preset = "claim";         // a name in configs/presets/ or a TOML file
  std::vector<std::string> conditions;  // only these (comma lists allowed) and their init chains
  int collect_episodes = 0;
  int episodes = 0;                     // evaluation episodes per task
  std::vector<std::string> eval_tasks;  // split or task list
  std::vector<std::string> set;         // run-file overrides for every condition
  int parallel = 0;
  int threads = 0;                      // training intra-op threads, shared (train.threads)
};

struct Condition {
  std::string name;
  std::string config;            // run file
  std::vector<std::string> set;  // preset + condition + command-line overrides
  int chunk = 1;
  std::string init;              // fine-tune from this condition's run (trained first)
  bool evaluate = true;          // eval = false: trained only (e.g. a first stage)
  std::vector<std::string> eval_tasks;  // resolved; the preset's [eval] tasks unless set
};

// The condition called `name`; nullptr if none.
template <class Job>
const Job* FindByName(const std::vector<Job>& jobs, const std::string& name) {
  for (const Job& j : jobs)
    if (j.name == name) return &j;
  return nullptr;
}

// The training order of a chain, shared by the plan and both schedulers: the first job not yet
// started whose init (the condition it starts from) is no longer in `unfinished`; jobs.size()
// if none is ready. `unfinished` holds the jobs that are still to train or training.
template <class Job>
size_t NextReady(const std::vector<Job>& jobs, const std::vector<bool>& started,
                 const std::set<std::string>& unfinished) {
  for (size_t i = 0; i < jobs.size(); ++i)
    if (!started[i] && unfinished.count(jobs[i].init) == 0) return i;
  return jobs.size();
}

template <class Job>
std::set<std::string> Names(const std::vector<Job>& jobs) {
  std::set<std::string> names;
  for (const Job& j : jobs) names.insert(j.name);
  return names;
}

// Whether jobs[i] can never train while another of `jobs` does: every other job is one it starts
// from (directly or down a chain of inits) or one that starts from it. Such a job, e.g. the
// perception run every condition is fine-tuned from, gets all the intra-op threads.
template <class Job>
bool TrainsAlone(const std::vector<Job>& jobs, size_t i) {
  auto descends = [&](const Job& job, const std::string& ancestor) {
    for (const Job* at = FindByName(jobs, job.init); at != nullptr; at = FindByName(jobs, at->init))
      if (at->name == ancestor) return true;
    return false;
  };
  for (size_t o = 0; o < jobs.size(); ++o)
    if (o != i && !descends(jobs[i], jobs[o].name) && !descends(jobs[o], jobs[i].name))
      return false;
  return true;
}

// The one-at-a-time training order (NextReady until every job is placed): each job after the
// one it starts from. Error on an init cycle.
template <class Job>
std::vector<size_t> TrainingOrder(const std::vector<Job>& jobs) {
  std::vector<bool> started(jobs.size(), false);
  std::set<std::string> unfinished = Names(jobs);
  std::vector<size_t> order;
  while (order.size() < jobs.size()) {
    const size_t i = NextReady(jobs, started, unfinished);
    MUVLA_CHECK(i < jobs.size(), "reproduce: no condition is ready to train (init cycle)");
    started[i] = true;
    unfinished.erase(jobs[i].name);
    order.push_back(i);
  }
  return order;
}

struct Preset {
  std::string source;  // the preset file
  std::string name;    // its stem ("recall"): released runs are <name>/<condition>
  std::vector<std::string> collect_tasks;
  std::map<std::string, int> collect_episodes;  // per task
  uint64_t collect_seed = 0;
  int collect_min_length = 10;
  double collect_noise = 0;     // DART noise of the expert's executed actions (collect --noise)
  int collect_hold = 0;         // steps kept after the first success (collect --hold)
  sim::TaskParams task_params;  // collect and eval alike
  std::vector<Condition> conditions;
  int train_threads = 0;
  int train_parallel = 1;
  std::vector<std::string> eval_tasks;
  int eval_episodes = 100;
  int eval_num_envs = 8;
  int eval_env_threads = 0;
  int eval_threads = 0;
  // [table] paper: the paper's table (eval/paper_table.h), relative to the preset file, whose
  // values and differences reproduce's table puts beside each condition it has ("" = none)
  std::string table_paper;
};

// Loads and checks the preset (every key used, inits naming conditions, no cycles, run files
// present), keeping the chosen conditions and the chains they start from, in declaration order,
// and collecting only the tasks they train on.
Preset LoadPreset(const PresetRequest& request);

// "a,b" "c" -> a, b, c (empty parts dropped).
std::vector<std::string> SplitCommaList(const std::vector<std::string>& args);

// The tasks the evaluated conditions run on, each once, in order of first appearance.
std::vector<std::string> EvalTasks(const Preset& p);

// The collected tasks a condition trains on: each [train] data entry's last path component,
// which must be a task the preset collects; all of them when the run file names no data.
std::vector<std::string> TrainTasks(const Preset& p, const Condition& c);

// The condition's overrides plus train.data pointed at DIR/data/<task>.
std::vector<std::string> TrainOverrides(const Preset& p, const Condition& c,
                                        const std::string& data_dir);

// How `task`'s demonstrations are collected: {"task", "episodes", "seed", "min_length",
// "task_params"[, "noise"][, "hold"]}, as the collect stage's marker records it.
nlohmann::json CollectRequest(const Preset& p, const std::string& task);

}  // namespace muvla::cli
