// The benchmark protocol (spec §1.10): per task, episodes i = 0…N-1 seeded 4242424242 + i
// (uint64), success_once per episode, per-task SR = mean(success_once).
//
// Results JSON (written atomically after every episode, so an interrupted run resumes where it
// stopped: episodes already in the file are kept and skipped):
//   { "format": "muvla-eval", "format_version": 1, "policy": "...", "simulator": "MuJoCo 2.2.2",
//     "seed_base": 4242424242, "episodes_per_task": N, "params": {...},
//     "tasks": { "<task>": { "success_rate": x, "episodes_done": n, "mean_length": l,
//                             "episodes": [ {"i", "seed", "success_once", "length",
//                                            "first_success", "return", "info": {...}} ] } },
//     "mean_success_rate": x }
// Resuming with another policy, episode count or parameters is an Error naming the mismatch.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/policy.h"
#include "sim/task.h"

namespace muvla::eval {

constexpr uint64_t kEvalSeedBase = 4242424242ULL;

// Seeds 4242424242 + i, i = 0…episodes-1.
std::vector<uint64_t> BenchmarkSeeds(int episodes);

struct BenchmarkConfig {
  std::vector<std::string> tasks;  // registry ids
  int episodes = 50;
  sim::TaskParams params;          // applied to every task
  int num_envs = 1;
  std::string out_path;            // empty: no file, no resume
  bool progress = true;            // progress line on stderr
};

// Runs (or resumes) the benchmark and returns the results document described above.
nlohmann::json RunBenchmark(const BenchmarkConfig& config, Policy* policy);

}  // namespace muvla::eval
