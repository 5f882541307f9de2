// muvla table RUN.json... [--csv FILE] [--md FILE] [--measured] [--paper TABLE.json]
// The paper's Table 1 layout from results files written by `muvla eval --out`: rows =
// environments grouped by split with group averages and the overall average, columns =
// conditions (one per file, titled by the run's condition name or the file stem). Markdown goes
// to stdout (and to --md), CSV to --csv. Missing cells are "–" (Markdown) or empty (CSV);
// --measured leaves out the environments (and groups) no file has. --paper adds, beside each
// condition the paper has, its value and the difference (eval/paper_table.h; the paper's own
// table is docs/data/paper/table1.json); with --paper and no results file, the paper's table.
// muvla table --check-doc DOC.md... | --update-doc DOC.md... [--root DIR]
//   The tables a document marks with <!-- muvla table ... --> (cli/doc_tables.h): --check-doc
//   exits 1 naming each one that differs from its results files, --update-doc rewrites them.
#include <cstdio>

#include <fmt/format.h>

#include "cli/commands.h"
#include "cli/doc_tables.h"
#include "core/error.h"
#include "core/files.h"
#include "eval/paper_table.h"
#include "eval/table.h"

namespace muvla::cli {

namespace {

struct TableArgs {
  std::vector<std::string> results;
  std::string csv;
  std::string md;
  bool measured = false;
  std::string paper;
  std::vector<std::string> check_doc, update_doc;
  std::string root = ".";
};

void RunDocTables(const TableArgs& args) {
  MUVLA_CHECK(args.results.empty() && args.paper.empty(), "table: results files (and --paper) "
              "and --check-doc/--update-doc exclude each other (a document names its own files)");
  std::vector<std::string> stale;
  for (const bool update : {false, true}) {
    for (const std::string& doc : update ? args.update_doc : args.check_doc) {
      const DocTables t = SyncDocTables(doc, args.root, update);
      const std::string state = t.stale.empty() ? "all match their results files"
                                : fmt::format("{} {}", t.stale.size(), update ? "rewritten" : "stale");
      std::printf("%s: %d table%s, %s\n", doc.c_str(), t.tables, t.tables == 1 ? "" : "s",
                  state.c_str());
      if (!update) stale.insert(stale.end(), t.stale.begin(), t.stale.end());
    }
  }
  for (const std::string& s : stale) std::fprintf(stderr, "table: %s\n", s.c_str());
  MUVLA_CHECK(stale.empty(), "table: {} stale table{} (regenerate: muvla table --update-doc FILE)",
              stale.size(), stale.size() == 1 ? "" : "s");
}

void RunTable(const TableArgs& args) {
  if (!args.check_doc.empty() || !args.update_doc.empty()) return RunDocTables(args);
  MUVLA_CHECK(!args.results.empty() || !args.paper.empty(),
              "table: results files (or --paper, or --check-doc/--update-doc) needed");
  std::vector<eval::TableColumn> columns;
  for (const std::string& path : args.results) columns.push_back(eval::LoadTableColumn(path));
  if (!args.paper.empty())
    columns = eval::WithPaperColumns(columns, eval::LoadPaperTable(args.paper));
  std::vector<eval::TableRow> rows = eval::BuildTable(&columns);
  if (args.measured) rows = eval::MeasuredRows(rows, &columns);
  const std::string md = eval::FormatTableMarkdown(columns, rows);
  std::fwrite(md.data(), 1, md.size(), stdout);
  if (!args.md.empty()) core::WriteFileAtomic(args.md, md);
  if (!args.csv.empty()) core::WriteFileAtomic(args.csv, eval::FormatTableCsv(columns, rows));
}

}  // namespace

void AddTableCommand(CLI::App& app) {
  auto args = std::make_shared<TableArgs>();
  CLI::App* cmd =
      app.add_subcommand("table", "Table 1 (SR per environment and condition) from results files");
  cmd->add_option("results", args->results, "Results JSON files (one column each)");
  cmd->add_option("--csv", args->csv, "Also write the table as CSV to this file");
  cmd->add_option("--md", args->md, "Also write the Markdown table to this file");
  cmd->add_flag("--measured", args->measured,
                "Only the environments some file has results for (and their groups' averages)");
  cmd->add_option("--paper", args->paper,
                  "The paper's table (docs/data/paper/table1.json): its value and the difference "
                  "beside each condition it has; alone, the paper's table");
  cmd->add_option("--check-doc", args->check_doc,
                  "Check the marked tables of these Markdown files against their results files");
  cmd->add_option("--update-doc", args->update_doc,
                  "Regenerate the marked tables of these Markdown files");
  cmd->add_option("--root", args->root, "The directory the marked tables' paths are relative to")
      ->capture_default_str();
  cmd->callback([args] { RunTable(*args); });
}

}  // namespace muvla::cli
