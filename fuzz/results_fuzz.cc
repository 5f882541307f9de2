// libFuzzer target for results JSON (`muvla eval --out`) as `muvla table` reads it:
// eval::LoadTableColumn, then the table built and formatted from it. Contract: any bytes
// either load or throw core::Error; a loaded column always builds and formats.
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "core/error.h"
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
  std::vector<eval::TableColumn> columns;
  try {
    columns.push_back(eval::LoadTableColumn(in.path()));
  } catch (const core::Error&) {
    return 0;
  }
  const std::vector<eval::TableRow> rows = eval::BuildTable(&columns);
  (void)eval::FormatTableMarkdown(columns, rows);
  (void)eval::FormatTableCsv(columns, rows);
  (void)eval::MeasuredRows(rows);
  return 0;
}
