// The training stage of `muvla reproduce`: the preset's conditions trained in `muvla train`
// child processes, several at a time, each chain in order.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "cli/stage_log.h"
#include "cli/train_runner.h"

namespace muvla::cli {

struct PendingTrain {
  std::string name;
  std::string init;  // the condition whose run it starts from ("" = none)
  TrainRequest req;
  int64_t batches = 0;  // left to train: the scheduling weight
};

// Trains the pending conditions `parallel` at a time, each in a child process with
// threads / parallel intra-op threads (at least 1; all `threads` for a job that cannot overlap
// another, TrainsAlone), the longest chain first (the most batches
// left on it, so the longest run does not start last) among those ready: a condition starts
// once the one it starts from (PendingTrain::init) has finished, and is not started if that one
// failed (nor are the conditions that start from it). Each child's
// output goes to <runs_dir>/<name>.log; every minute one line per running child repeats its
// latest progress. A failed child is reported with its log's last line; the others still
// finish (their checkpoints are kept), then the stage fails naming every failed condition.
// SIGTERM, SIGINT or SIGHUP to this process is passed on to every running child (SIGTERM),
// which are waited for before the stage fails: no training outlives an interrupted reproduce;
// their last checkpoints are kept, and a rerun resumes them.
void TrainInParallel(std::vector<PendingTrain> pending, int parallel, int threads,
                     const std::string& runs_dir, StageLog* log);

}  // namespace muvla::cli
