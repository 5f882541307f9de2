// Demonstration collection (spec §1.11, muvla rules): scripted-expert episodes with seeds
// seed, seed+1, …; keep only success_once episodes, cut each at its first success step
// (the step at which success first holds is the last one kept), drop episodes shorter than
// `min_length`, store obs_t before action_t, actions clipped to [-1, 1].
//
// Files: <out>/<task>/ep_<seed>.safetensors (data::WriteEpisode, atomic per episode) and
// <out>/<task>/collect.json (task, noise, task parameters: resuming under other ones is
// refused, so clean and noisy demonstrations never share a directory). Resuming
// is free: a seed whose file exists is counted as kept and not re-run; rejected seeds are
// re-simulated (deterministic, so they are rejected again). Seeds overlapping the evaluation
// range [4242424242, 4242424242 + 100000) are refused.
//
// Noise injection (DART, Laskey et al. 2017): with `noise` > 0 the executed action is the
// expert's plus N(0, noise²) on the translation dims 0–2, scaled by the step's commanded speed
// (see NoisyExpertPolicy; clipped to [-1, 1]), while the
// recorded label stays the expert's clean action in the state the noisy rollout reached. The
// demonstrations then cover states off the expert's own path, labelled with the correction, and
// continuing the motion seen in the proprio no longer fits the labels: the direction has to be
// read from the images. The noise stream restarts from the episode seed
// (NoisyExpertPolicy::SeedEpisode), so the same seed gives the same episode. Episodes record
// the sigma as info.expert_noise.
//
// Hold (`hold` > 0, a muvla option; upstream cuts at the first success): each kept episode goes
// on for `hold` steps after its first success, so the demonstrations end with the expert at
// rest. Recorded as info.expert_hold and in collect.json.
#pragma once

#include <cstdint>
#include <string>

#include "sim/task.h"

namespace muvla::eval {

struct CollectConfig {
  std::string task;
  int episodes = 250;  // episodes to keep
  uint64_t seed = 0;   // first seed
  std::string out_dir;
  int min_length = 10;   // upstream rule: drop episodes shorter than 10 steps
  int max_attempts = 0;  // 0 = 4 × episodes + 100
  sim::TaskParams params;
  double noise = 0;  // σ of the executed-action noise (translation dims), 0 = none
  // Steps kept after the first success (the expert settling at its goal; fewer when the episode
  // ends first). 0 is the upstream rule. A policy cloned from demonstrations cut at the first
  // success never sees the expert come to rest, and success needs a static arm.
  int hold = 0;
  bool progress = true;
};

struct CollectStats {
  int kept = 0;       // including files already present
  int resumed = 0;    // of which were already on disk (checked: structure, checksum, task, seed)
  int recollected = 0;  // files on disk that failed that check, deleted and collected again
  int failed = 0;     // no success within the horizon
  int too_short = 0;  // success but shorter than min_length
  int attempts = 0;
  uint64_t next_seed = 0;
  double mean_length = 0;  // of every kept episode, those already on disk included
};

CollectStats CollectDemonstrations(const CollectConfig& config);

}  // namespace muvla::eval
