// The task splits of the paper's Table 1 ("Per-environment SR on all 23 MIKASA-Robo-VLA
// environments"): 5 training tasks (in-distribution), 11 held-out tasks with matched memory
// semantics, 7 held-out tasks with novel memory semantics. Ids are the upstream ids
// ("<Name>-VLA-v0"); the order within a split is the paper's row order.
//
// Split names: "train" | "matched" | "novel" | "all" (= train, matched, novel in table order).
// Torch-free; the lists are constants and do not depend on which tasks are registered, so the
// table can be laid out before every task exists. Resolving a task list against the registry
// (ResolveTaskList) is where missing tasks are reported.
#pragma once

#include <string>
#include <vector>

namespace muvla::eval {

struct TableSplit {
  std::string id;                  // "train" | "matched" | "novel"
  std::string title;               // the paper's group title
  std::vector<std::string> tasks;  // upstream ids in table order
};

// The three groups of Table 1 in table order.
const std::vector<TableSplit>& TableSplits();

// True for "train", "matched", "novel", "all" (case-insensitive).
bool IsSplitName(const std::string& name);

// Task ids of a split ("all": the 23 in table order). Unknown name -> Error listing the splits.
std::vector<std::string> SplitTasks(const std::string& split);

// The split id ("train" | "matched" | "novel") of a task id, or "" when the task is in none
// (e.g. the procedural DelayedCue tasks). Case-insensitive.
std::string SplitOfTask(const std::string& task);

// The table's row label: the id without the "-VLA-v0" / "-v0" suffix ("ShellGamePush").
std::string DisplayName(const std::string& task);

// The LIBERO-style suites (docs/TASKS.md, "LIBERO-style suites"), not part of Table 1:
// "libero-spatial" | "libero-object" | "libero-goal" | "libero-long", and "libero" (the four in
// that order). Case-insensitive; like the splits, constants independent of the registry.
bool IsSuiteName(const std::string& name);
// The suite's task ids in order ("libero-goal": LiberoGoal0-v0 … LiberoGoal9-v0). Unknown
// name -> Error listing the suites.
std::vector<std::string> SuiteTasks(const std::string& suite);

// Expands CLI task arguments: each argument is a split or suite name or a comma-separated list
// of task ids and split or suite names. Returns canonical registry ids, deduplicated, in first-seen order.
// Errors: an empty list; an unknown task id (lists the valid ids); split tasks that are not
// registered yet (the message lists every missing id).
std::vector<std::string> ResolveTaskList(const std::vector<std::string>& args);

}  // namespace muvla::eval
