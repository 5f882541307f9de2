// The benchmark protocol (spec §1.10): per task, episodes i = 0…N-1 seeded 4242424242 + i
// (uint64), success_once per episode, per-task SR = mean(success_once).
//
// Results JSON (written atomically after every episode, so an interrupted run resumes where it
// stopped: episodes already in the file are kept and skipped):
//   { "format": "muvla-eval", "format_version": 2, "simulator": "MuJoCo 2.2.2",
//     "policy": "expert" | "vla:<checkpoint dir>[ (hard goal)][ (bfloat16 products)]" | ...,
//     "condition": "muvla-k2",          // table column title; absent: the file stem is used
//     "eval_mode": "receding" | "chunk", "chunk": N,
//     "checkpoint": {"path", "dir", "step", "weights_sha256"} | null,
//     "config": {...the checkpoint's config.json...} | null, "run_config": {...} | null,
//     "training_cost": {...the run directory's cost.json...}   (absent when unknown)
//     "seed_base": 4242424242, "episodes_per_task": N, "params": {...},
//     "tasks": { "<task>": { "success_rate": x, "episodes_done": n, "mean_length": l,
//                             "seconds": s,   (wall time of its episodes, summed over resumes)
//                             "outcome_means": {...},   (per key of Task::episode_outcome(),
//                                                        over the episodes that record it)
//                             "episodes": [ {"i", "seed", "success_once", "length",
//                                            "first_success", "return", "info": {...},
//                                            "outcome": {...}} ] } },
//     "mean_success_rate": x }
// Resuming with another checkpoint (weights SHA-256), eval mode, policy, episode count or
// parameters is an Error naming the mismatch. Tasks may be added to an existing file.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/policy.h"
#include "sim/task.h"

namespace muvla::eval {

constexpr uint64_t kEvalSeedBase = 4242424242ULL;
// The validation range (`muvla eval --validation`): episode i seeded 3000000000 + i, disjoint
// from the protocol's seeds and from collection's (muvla collect refuses both ranges). Recipe
// decisions are made here; the protocol seeds are for reporting once.
constexpr uint64_t kValidationSeedBase = 3000000000ULL;
constexpr uint64_t kReservedSeedSpan = 100000;  // each range's length

// Seeds base + i, i = 0…episodes-1 (the protocol's by default).
std::vector<uint64_t> BenchmarkSeeds(int episodes, uint64_t base = kEvalSeedBase);

struct BenchmarkConfig {
  std::vector<std::string> tasks;  // registry ids
  int episodes = 50;
  uint64_t seed_base = kEvalSeedBase;  // kEvalSeedBase (protocol) or kValidationSeedBase
  sim::TaskParams params;          // applied to every task
  int num_envs = 1;
  int env_threads = 0;             // threads stepping the environments (0: RolloutEnvThreads)
  bool pipeline = true;            // RolloutConfig::pipeline
  std::string out_path;            // empty: no file, no resume
  // Per-step CSV of the episodes this call runs (episodes kept from a resumed file are not in
  // it): task,i,seed,t,phase, the proprio o_t (tcp_x…gripper), the executed action a0…a6,
  // reward and success of the step. Written atomically after every task. Empty: none.
  std::string trace_path;
  bool progress = true;            // progress line on stderr
  bool allow_more_episodes = false;  // resume a file with fewer episodes_per_task (extends it)
  // recorded in the file; checkpoint.weights_sha256, eval_mode and chunk are checked on resume
  std::string condition;           // "" = not recorded (the table then uses the file stem)
  std::string eval_mode = "receding";  // "receding" | "chunk"
  int chunk = 1;                   // actions executed per query
  nlohmann::json checkpoint;       // null for reference policies
  nlohmann::json config;           // the checkpoint's resolved config.json, or null
  nlohmann::json run_config;       // the run directory's run_config.json, or null
  nlohmann::json training_cost;    // the run directory's cost.json, or null (not checked)
};

// True when the results file at `path` exists and holds `episodes` episodes for every task.
bool BenchmarkComplete(const std::string& path, const std::vector<std::string>& tasks,
                       int episodes);
// Task parameters as a results file records them ("params": {"cue_steps": "2", ...}).
nlohmann::json TaskParamsJson(const sim::TaskParams& params);

// Runs (or resumes) the benchmark and returns the results document described above.
nlohmann::json RunBenchmark(const BenchmarkConfig& config, Policy* policy);

}  // namespace muvla::eval
