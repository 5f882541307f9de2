#include "cli/doc_tables.h"

#include <sstream>

#include <fmt/format.h>

#include "core/error.h"
#include "core/files.h"
#include "eval/paper_table.h"
#include "eval/table.h"

namespace muvla::cli {

namespace {

constexpr const char* kBegin = "<!-- muvla table ";
constexpr const char* kEnd = "<!-- end muvla table -->";

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

bool StartsWith(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

// The Markdown of `muvla table` for the marker's arguments ("[--measured] [--paper TABLE]
// FILE...").
std::string TableFor(const std::string& args, const std::string& root, const std::string& where) {
  std::istringstream in(args);
  std::vector<std::string> files;
  bool measured = false;
  std::string paper;
  for (std::string tok; in >> tok;) {
    if (tok == "--measured") {
      measured = true;
    } else if (tok == "--paper") {
      MUVLA_CHECK(bool(in >> paper) && !StartsWith(paper, "-"),
                  "{}: --paper in the table marker needs the paper table's path", where);
    } else {
      MUVLA_CHECK(!StartsWith(tok, "-"), "{}: unknown option '{}' in the table marker (only "
                  "--measured, --paper TABLE and results files)", where, tok);
      files.push_back(tok);
    }
  }
  MUVLA_CHECK(!files.empty() || !paper.empty(), "{}: the table marker names no results file",
              where);
  std::vector<eval::TableColumn> columns;
  for (const std::string& f : files) {
    try {
      columns.push_back(eval::LoadTableColumn(root + "/" + f));
    } catch (const core::Error& e) {
      MUVLA_FAIL("{}: {}", where, e.what());
    }
    columns.back().source = f;  // as the document cites it, not where this machine has it
  }
  if (!paper.empty()) {
    try {
      columns = eval::WithPaperColumns(columns, eval::LoadPaperTable(root + "/" + paper), paper);
    } catch (const core::Error& e) {
      MUVLA_FAIL("{}: {}", where, e.what());
    }
  }
  std::vector<eval::TableRow> rows = eval::BuildTable(&columns);
  if (measured) rows = eval::MeasuredRows(rows, &columns);
  return eval::FormatTableMarkdown(columns, rows);
}

}  // namespace

DocTables SyncDocTables(const std::string& doc, const std::string& root, bool update) {
  const std::string text = core::ReadFile(doc);
  const std::vector<std::string> lines = Lines(text);
  DocTables result;
  std::string out;
  for (size_t i = 0; i < lines.size(); ++i) {
    out += lines[i] + "\n";
    if (!StartsWith(lines[i], kBegin)) continue;
    const std::string where = fmt::format("{}:{}", doc, i + 1);
    const size_t close = lines[i].rfind("-->");
    MUVLA_CHECK(close != std::string::npos && close >= std::string(kBegin).size(),
                "{}: the table marker does not end with '-->' on its line", where);
    const std::string args =
        lines[i].substr(std::string(kBegin).size(), close - std::string(kBegin).size());
    size_t end = i + 1;
    while (end < lines.size() && lines[end] != kEnd) {
      MUVLA_CHECK(!StartsWith(lines[end], kBegin), "{}: a table marker opens before '{}' closes "
                  "the one of line {}", fmt::format("{}:{}", doc, end + 1), kEnd, i + 1);
      ++end;
    }
    MUVLA_CHECK(end < lines.size(), "{}: the table is not closed by a '{}' line", where, kEnd);
    const std::string want = TableFor(args, root, where);
    std::string have;
    for (size_t j = i + 1; j < end; ++j) have += lines[j] + "\n";
    ++result.tables;
    if (have != want) {
      const std::vector<std::string> a = Lines(have), b = Lines(want);
      size_t k = 0;
      while (k < a.size() && k < b.size() && a[k] == b[k]) ++k;
      result.stale.push_back(fmt::format(
          "{}: the table differs from its results files at line {}: '{}' in the document, '{}' "
          "from the files",
          where, i + 2 + k, k < a.size() ? a[k] : "(end)", k < b.size() ? b[k] : "(end)"));
    }
    out += want;
    out += std::string(kEnd) + "\n";
    i = end;
  }
  if (!text.empty() && text.back() != '\n') out.pop_back();
  if (update && out != text) core::WriteFileAtomic(doc, out);
  return result;
}

}  // namespace muvla::cli
