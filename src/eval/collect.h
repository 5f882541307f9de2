// Demonstration collection (spec §1.11, muvla rules): scripted-expert episodes with seeds
// seed, seed+1, …; keep only success_once episodes, cut each at its first success step
// (the step at which success first holds is the last one kept), drop episodes shorter than
// `min_length`, store obs_t before action_t, actions clipped to [-1, 1].
//
// Files: <out>/<task>/ep_<seed>.safetensors (data::WriteEpisode, atomic per episode). Resuming
// is free: a seed whose file exists is counted as kept and not re-run; rejected seeds are
// re-simulated (deterministic, so they are rejected again). Seeds overlapping the evaluation
// range [4242424242, 4242424242 + 100000) are refused.
#pragma once

#include <cstdint>
#include <string>

#include "sim/task.h"

namespace muvla::eval {

struct CollectConfig {
  std::string task;
  int episodes = 250;          // episodes to keep
  uint64_t seed = 0;           // first seed
  std::string out_dir;
  int min_length = 10;         // upstream rule: drop episodes shorter than 10 steps
  int max_attempts = 0;        // 0 = 4 × episodes + 100
  sim::TaskParams params;
  bool progress = true;
};

struct CollectStats {
  int kept = 0;                // including files already present
  int resumed = 0;             // of which were already on disk
  int failed = 0;              // no success within the horizon
  int too_short = 0;           // success but shorter than min_length
  int attempts = 0;
  uint64_t next_seed = 0;
  double mean_length = 0;      // of the episodes written in this run
};

CollectStats CollectDemonstrations(const CollectConfig& config);

}  // namespace muvla::eval
