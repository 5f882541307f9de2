// Table 1 of the paper from results files: rows = environments grouped by split (training /
// held-out matched / held-out novel, eval/splits.h) with a group average after each group and
// the average over all environments at the end; columns = conditions, one per results file.
//
// A column's title is the file's "condition" (the training run's name, written by `muvla eval`)
// or, when absent, the file stem. A cell is the task's success rate; a task the file lacks is
// missing ("–" in Markdown, an empty field in CSV). A group average is the mean over the group's
// environments; when a column lacks some of them it is the mean over those present, marked
// "(n/N)" in Markdown (in CSV the empty task cells above it show it). When some file has a task
// of the LIBERO-style suites (eval/splits.h, SuiteTasks), a second block follows: one group per
// suite with its average and an overall average over the 40 tasks, apart from Table 1's. Tasks
// that belong to no split or suite (e.g. DelayedCue3-v0) are listed in an extra "Other tasks"
// group that is in no average. Torch-free.
#pragma once

#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace muvla::eval {

struct TableColumn {
  std::string title;                         // condition name, as the table shows it
  std::string condition;                     // the file's condition (or stem), without suffixes
  std::string source;                        // results file
  // kResults: a results file. kPaper: the paper's values (eval/paper_table.h), its group
  // averages as printed (printed_averages) instead of the means of its cells. kDifference:
  // row by row, column difference_of[0] minus column difference_of[1] (ours − paper).
  enum class Kind { kResults, kPaper, kDifference } kind = Kind::kResults;
  std::map<std::string, double> printed_averages;  // kPaper: "train" | ... | "all" -> value
  int difference_of[2] = {-1, -1};                 // kDifference: column indices
  std::string note;                                // kPaper: the paper's column title and note
  int episodes = 0;                          // episodes_per_task
  std::map<std::string, double> sr;          // task id -> success rate
  std::map<std::string, int> episodes_done;  // task id -> episodes in the file
  // the file's training_cost (absent: NaN / -1)
  double train_wall_s = std::numeric_limits<double>::quiet_NaN();
  double peak_rss_mib = std::numeric_limits<double>::quiet_NaN();
  int64_t train_steps = -1, train_samples = -1;
  // the evaluation's wall time: the sum of the tasks' "seconds" (NaN when no task records it)
  double eval_wall_s = std::numeric_limits<double>::quiet_NaN();
};

// Reads a results JSON (format "muvla-eval"); errors name the file and what is wrong.
TableColumn LoadTableColumn(const std::string& path);

struct TableRow {
  enum Kind { kGroupTitle, kTask, kAverage, kOverall } kind = kTask;
  std::string split;          // "train" | "matched" | "novel" | "all" | "libero-spatial" | ...
                              // | "libero" | "other"
  std::string label;          // display name, group title or "Average (5 envs)"
  std::vector<double> value;  // per column; NaN = missing
  std::vector<int> count;     // averages: environments present per column
  int expected = 1;           // averages: environments in the group
};

// The table's rows (paper layout). Column titles that repeat get " #2", " #3" appended. A
// kDifference cell is its two columns' difference where both have a value; of an average, only
// where the first column has every environment of the group (a partial mean is not the paper's).
std::vector<TableRow> BuildTable(std::vector<TableColumn>* columns);

// The rows of `rows` that hold a measurement: task rows with a value in some results column
// (Kind::kResults, or any column when `columns` is null), the groups (title and average) that
// keep a task row, and the overall average when any task row is left. For results of a few
// tasks (a single-task preset) instead of 23 rows of "–".
std::vector<TableRow> MeasuredRows(const std::vector<TableRow>& rows,
                                   const std::vector<TableColumn>* columns = nullptr);

// Whether some column has a value for every environment of the paper's table (TableSplits).
bool AnyColumnComplete(const std::vector<TableColumn>& columns);

// Markdown: a pipe table (values with 2 decimals as in the paper, differences signed) and a list
// of the sources with each run's training cost (steps, samples, wall time, peak memory) and
// evaluation wall time when the file records them, and each paper column's title.
std::string FormatTableMarkdown(const std::vector<TableColumn>& columns,
                                const std::vector<TableRow>& rows);
// CSV: header "split,kind,environment,<title>..." (kind: task | average | overall; group title
// rows are left out); values with 4 decimals; missing = "". Fields are quoted when needed. Then
// rows "cost,cost,train_wall_s|peak_rss_mib|train_samples,..." when any file records a cost,
// and "cost,cost,eval_wall_s,..." when any records its evaluation time.
std::string FormatTableCsv(const std::vector<TableColumn>& columns,
                           const std::vector<TableRow>& rows);

}  // namespace muvla::eval
