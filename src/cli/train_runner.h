// Training one condition from a run file: the code path of `muvla train`, shared with
// `muvla reproduce` (which calls it in-process instead of shelling out).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "cli/run_config.h"
#include "data/dataset.h"
#include "data/stats.h"
#include "model/tokenizer.h"

namespace muvla::cli {

struct TrainRequest {
  std::string config;            // run file (TOML with [model] and [train])
  std::string out;               // run directory (overrides train.out; "" = the file's)
  int64_t steps = 0;             // overrides train.steps when > 0
  bool resume = false;           // continue the run in <out> from its newest checkpoint
  bool overwrite = false;        // replace the run in <out> (its entries are deleted first)
  std::string init;              // fine-tune from this checkpoint
  std::vector<std::string> set;  // run-file overrides key=value (TOML values)
  int threads = 0;               // intra-op threads (0 = the run file's)
};

// A run's normalisation statistics and vocabulary: those of `checkpoint` when given (a resumed
// run's first checkpoint, or the --init one: they are fixed there), else computed from `pool`
// (train.gripper_normalized; the vocabulary at model.vocab_size).
std::pair<data::NormStats, model::Tokenizer> StatsAndVocabulary(const RunConfig& rc,
                                                                const data::EpisodePool& pool,
                                                                const std::string& checkpoint);

// The `muvla train` arguments (after the program name) that run `request` with `threads`
// intra-op threads (0: the run file's): what reproduce starts and what provenance.json records.
std::vector<std::string> TrainCommandArgs(const TrainRequest& request, int threads);

// A run directory holds exactly one run: training into one that holds a run is refused unless
// `resume` (continue it from its newest complete checkpoint, also when `latest` is missing) or
// `overwrite` (delete the old run's entries first; refused when the directory holds anything a
// run does not write). SIGTERM / SIGINT / SIGHUP save a checkpoint and end with core::Interrupted;
// a second one ends the process at once.
// Loads the run file with its overrides, pools the data, fixes statistics and vocabulary (from
// the run's first checkpoint when resuming, from --init when fine-tuning), trains and writes
// checkpoints, <out>/cost.json (wall time, peak memory, threads, over every process that trained
// the run) and <out>/provenance.json (one entry per process: the command, the commit and whether
// the build's tree was dirty, the start time). Returns the final checkpoint directory. Errors name the file and the problem.
std::string TrainCondition(const TrainRequest& request);

}  // namespace muvla::cli
