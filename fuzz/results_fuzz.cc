// libFuzzer target for the JSON files `muvla table` reads: results (`muvla eval --out`) through
// eval::LoadTableColumn, and the paper's table (`--paper`) through eval::LoadPaperTable, each
// then built and formatted into the table (a paper table also beside a results column of one of
// its conditions). Contract: any bytes either load or throw core::Error; what loads always
// builds and formats.
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "core/error.h"
#include "eval/paper_table.h"
#include "eval/table.h"
#include "fuzz_file.h"
#include "sim/task.h"

// The table's splits name tasks through the registry; the parser under test never needs a
// simulated task, so this target links an empty registry instead of MuJoCo.
namespace muvla::sim {
const std::vector<TaskEntry>& Registry() {
  static const std::vector<TaskEntry> none;
  return none;
}
const TaskEntry& FindTask(const std::string& name) {
  MUVLA_FAIL("fuzz registry: no task '{}'", name);
}
}  // namespace muvla::sim

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace muvla;
  const fuzz::InputFile in(data, size);
  const auto format = [](std::vector<eval::TableColumn> columns) {
    const std::vector<eval::TableRow> rows = eval::BuildTable(&columns);
    (void)eval::FormatTableMarkdown(columns, rows);
    (void)eval::FormatTableCsv(columns, rows);
    (void)eval::MeasuredRows(rows, &columns);
  };
  std::vector<eval::TableColumn> columns;
  try {
    columns.push_back(eval::LoadTableColumn(in.path()));
  } catch (const core::Error&) {
  }
  if (!columns.empty()) format(columns);
  eval::PaperTable paper;
  try {
    paper = eval::LoadPaperTable(in.path());
  } catch (const core::Error&) {
    return 0;
  }
  format(eval::WithPaperColumns({}, paper));
  eval::TableColumn ours;  // a results column of a condition the paper has, on its first tasks
  ours.title = ours.condition = paper.columns.front().id;
  for (const auto& [task, sr] : paper.columns.front().sr)
    if (ours.sr.size() < 3) ours.sr[task] = 1.0 - sr;
  format(eval::WithPaperColumns({ours}, paper));
  return 0;
}
