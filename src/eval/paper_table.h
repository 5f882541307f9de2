// The paper's Table 1 as data (docs/data/paper/table1.json, format "muvla-paper-table"), for
// `muvla table --paper`: beside each of our columns whose condition the paper has, its value and
// the difference ours − paper. Torch-free.
//
//   {"format": "muvla-paper-table", "source": "...",
//    "columns": [{"id": "muvla-k2", "title": "μVLA m = 64, K = 2",
//                 "success_rate": {"ShellGamePush-VLA-v0": 0.95, ...},   // all 23 environments
//                 "averages": {"train": 0.84, "matched": 0.23, "novel": 0.16, "all": 0.34},
//                 "averages_not_cell_means": [], "note": "..."}, ...]}
//
// `id` is our condition name (the results file's "condition"); the averages are the paper's as
// printed, used instead of the means of the rounded cells. A printed average that is not the
// mean of its cells within rounding (0.005) must be listed in averages_not_cell_means: the
// paper's π0.5 column is such a case, and an unlisted one is a transcription error.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "eval/table.h"

namespace muvla::eval {

struct PaperColumn {
  std::string id;                          // our condition name ("muvla-k2")
  std::string title;                       // the paper's column
  std::map<std::string, double> sr;        // task id -> success rate (every table task)
  std::map<std::string, double> averages;  // "train" | "matched" | "novel" | "all" -> as printed
  std::vector<std::string> averages_not_cell_means;
  std::string note;
};

struct PaperTable {
  std::string path;    // the file it was read from
  std::string source;  // the citation
  std::vector<PaperColumn> columns;
  const PaperColumn* Find(const std::string& id) const;  // nullptr when the paper lacks it
};

// Reads and checks a paper table: the format, unique ids, a success rate in [0, 1] for exactly
// the 23 environments of the table (eval/splits.h), the four averages, each within 0.005 + 1e-9
// of its cells' mean unless listed in averages_not_cell_means (and a listed one is not). Errors
// name the file, the column and the entry.
PaperTable LoadPaperTable(const std::string& path);

// The columns of `ours` with, after each one whose condition X the paper has, the paper's column
// ("X (paper)", Kind::kPaper) and the difference ours − paper ("Δ <title>", Kind::kDifference);
// with no column of ours, the paper's columns alone, in its order. `cited_as` is the table file's
// path as the sources list names it ("" = paper.path).
std::vector<TableColumn> WithPaperColumns(const std::vector<TableColumn>& ours,
                                          const PaperTable& paper,
                                          const std::string& cited_as = "");

}  // namespace muvla::eval
