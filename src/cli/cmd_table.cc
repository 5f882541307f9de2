// muvla table RUN.json... [--csv FILE] [--md FILE] [--measured]
// The paper's Table 1 layout from results files written by `muvla eval --out`: rows =
// environments grouped by split with group averages and the overall average, columns =
// conditions (one per file, titled by the run's condition name or the file stem). Markdown goes
// to stdout (and to --md), CSV to --csv. Missing cells are "–" (Markdown) or empty (CSV);
// --measured leaves out the environments (and groups) no file has.
#include <cstdio>

#include "cli/commands.h"
#include "core/files.h"
#include "eval/table.h"

namespace muvla::cli {

namespace {

struct TableArgs {
  std::vector<std::string> results;
  std::string csv;
  std::string md;
  bool measured = false;
};

void RunTable(const TableArgs& args) {
  std::vector<eval::TableColumn> columns;
  for (const std::string& path : args.results) columns.push_back(eval::LoadTableColumn(path));
  std::vector<eval::TableRow> rows = eval::BuildTable(&columns);
  if (args.measured) rows = eval::MeasuredRows(rows);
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
  cmd->add_option("results", args->results, "Results JSON files (one column each)")->required();
  cmd->add_option("--csv", args->csv, "Also write the table as CSV to this file");
  cmd->add_option("--md", args->md, "Also write the Markdown table to this file");
  cmd->add_flag("--measured", args->measured,
                "Only the environments some file has results for (and their groups' averages)");
  cmd->callback([args] { RunTable(*args); });
}

}  // namespace muvla::cli
