// Tables in Markdown documents (docs/RESULTS.md, README.md) that `muvla table` regenerates from
// the results files they cite, so that a table in the docs cannot drift from its data:
//   <!-- muvla table [--measured] [--paper TABLE] models/recall/rc5-k2-ft/results.json ... -->
//   ...exactly what `muvla table [--measured] [--paper TABLE] FILE...` prints...
//   <!-- end muvla table -->
// Paths in the marker are relative to the repository root (`root`), and the table names them as
// written. `muvla table --check-doc` fails on a stale table; `--update-doc` rewrites them.
#pragma once

#include <string>
#include <vector>

namespace muvla::cli {

struct DocTables {
  int tables = 0;                  // marker blocks found
  std::vector<std::string> stale;  // "doc:line: ..." for each table that differs from its files
};

// Regenerates every marked table of the Markdown file `doc`, reading results relative to `root`.
// With `update`, writes the file (atomically) when a table changed. Errors (an unclosed block, an
// unknown option, a missing or invalid results file) name the document and the line.
DocTables SyncDocTables(const std::string& doc, const std::string& root, bool update);

}  // namespace muvla::cli
