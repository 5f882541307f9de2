#include "eval/paper_table.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "eval/splits.h"

namespace muvla::eval {

const PaperColumn* PaperTable::Find(const std::string& id) const {
  for (const PaperColumn& c : columns)
    if (c.id == id) return &c;
  return nullptr;
}

namespace {

// the averages of a column: each split's and the overall one
constexpr const char* kAverages[] = {"train", "matched", "novel", "all"};

// j[key], which must be an object (its entries are then checked one by one)
const nlohmann::json& Object(const nlohmann::json& j, const std::string& key,
                             const std::string& where) {
  MUVLA_CHECK(j.contains(key) && j[key].is_object(), "{}: '{}' must be an object", where, key);
  return j[key];
}

double Rate(const nlohmann::json& v, const std::string& where) {
  MUVLA_CHECK(v.is_number() && v.get<double>() >= 0 && v.get<double>() <= 1,
              "{} must be a number in [0, 1], got {}", where, v.dump());
  return v.get<double>();
}

}  // namespace

PaperTable LoadPaperTable(const std::string& path) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(core::ReadFile(path));
  } catch (const nlohmann::json::exception& e) {
    MUVLA_FAIL("{}: not a paper table: invalid JSON ({})", path, e.what());
  }
  std::string format;
  if (doc.is_object()) core::ReadJsonField(doc, "format", format, path);
  MUVLA_CHECK(format == "muvla-paper-table",
              "{}: not a paper table: 'format' is not \"muvla-paper-table\"", path);
  PaperTable t;
  t.path = path;
  core::ReadJsonField(doc, "source", t.source, path);
  MUVLA_CHECK(!t.source.empty(), "{}: 'source' (the citation) is missing or empty", path);
  MUVLA_CHECK(doc.contains("columns") && doc["columns"].is_array() && !doc["columns"].empty(),
              "{}: 'columns' must be a non-empty array", path);
  const std::vector<std::string> all = SplitTasks("all");  // the table's environments
  std::set<std::string> ids;
  for (size_t i = 0; i < doc["columns"].size(); ++i) {
    const nlohmann::json& j = doc["columns"][i];
    std::string where = fmt::format("{}: columns[{}]", path, i);
    MUVLA_CHECK(j.is_object(), "{} must be an object", where);
    PaperColumn c;
    core::ReadJsonField(j, "id", c.id, where);
    MUVLA_CHECK(!c.id.empty(), "{}: 'id' (our condition name) is missing or empty", where);
    where = fmt::format("{}: column '{}'", path, c.id);
    MUVLA_CHECK(ids.insert(c.id).second, "{}: the id appears twice", where);
    core::ReadJsonField(j, "title", c.title, where);
    MUVLA_CHECK(!c.title.empty(), "{}: 'title' is missing or empty", where);
    core::ReadJsonField(j, "note", c.note, where);
    core::ReadJsonField(j, "averages_not_cell_means", c.averages_not_cell_means, where);
    for (const auto& [task, v] : Object(j, "success_rate", where).items()) {
      MUVLA_CHECK(std::find(all.begin(), all.end(), task) != all.end(),
                  "{}: success_rate names '{}', which is not one of the table's {} environments",
                  where, task, all.size());
      c.sr[task] = Rate(v, fmt::format("{}: success_rate of {}", where, task));
    }
    for (const std::string& task : all)
      MUVLA_CHECK(c.sr.count(task), "{}: success_rate lacks {}", where, task);
    const nlohmann::json& avg = Object(j, "averages", where);
    for (const auto& [split, v] : avg.items())
      MUVLA_CHECK(
          std::find(std::begin(kAverages), std::end(kAverages), split) != std::end(kAverages),
          "{}: averages names '{}' (train, matched, novel and all)", where, split);
    for (const std::string& name : c.averages_not_cell_means)
      MUVLA_CHECK(avg.contains(name),
                  "{}: averages_not_cell_means names '{}', which is no "
                  "average",
                  where, name);
    for (const char* split : kAverages) {
      MUVLA_CHECK(avg.contains(split), "{}: averages lacks '{}'", where, split);
      const double printed = Rate(avg[split], fmt::format("{}: averages.{}", where, split));
      c.averages[split] = printed;
      const std::vector<std::string> tasks = SplitTasks(split);
      double sum = 0;
      for (const std::string& task : tasks) sum += c.sr[task];
      const double mean = sum / double(tasks.size());
      const bool listed =
          std::count(c.averages_not_cell_means.begin(), c.averages_not_cell_means.end(), split) > 0;
      const bool agrees = std::fabs(mean - printed) <= 0.005 + 1e-9;
      MUVLA_CHECK(agrees || listed,
                  "{}: averages.{} is {:.2f} but its {} cells average {:.4f}: "
                  "a transcription error, or list '{}' in averages_not_cell_means",
                  where, split, printed, tasks.size(), mean, split);
      MUVLA_CHECK(!(agrees && listed),
                  "{}: averages_not_cell_means lists '{}', whose printed "
                  "{:.2f} is the mean of its cells ({:.4f})",
                  where, split, printed, mean);
    }
    t.columns.push_back(std::move(c));
  }
  return t;
}

namespace {

TableColumn PaperValues(const PaperColumn& p, const std::string& title, const std::string& source) {
  TableColumn c;
  c.kind = TableColumn::Kind::kPaper;
  c.title = title;
  c.condition = p.id;
  c.source = source;
  c.sr = p.sr;
  c.printed_averages = p.averages;
  c.note = fmt::format("the paper's \"{}\"{}", p.title, p.note.empty() ? "" : "; " + p.note);
  return c;
}

}  // namespace

std::vector<TableColumn> WithPaperColumns(const std::vector<TableColumn>& ours,
                                          const PaperTable& paper, const std::string& cited_as) {
  const std::string source = cited_as.empty() ? paper.path : cited_as;
  std::vector<TableColumn> out;
  if (ours.empty()) {
    for (const PaperColumn& p : paper.columns) out.push_back(PaperValues(p, p.id, source));
    return out;
  }
  for (const TableColumn& c : ours) {
    out.push_back(c);
    const PaperColumn* p =
        c.kind == TableColumn::Kind::kResults ? paper.Find(c.condition) : nullptr;
    if (p == nullptr) continue;
    out.push_back(PaperValues(*p, c.condition + " (paper)", source));
    TableColumn d;
    d.kind = TableColumn::Kind::kDifference;
    d.title = "Δ " + c.title;
    d.condition = c.condition;
    d.difference_of[0] = int(out.size()) - 2;
    d.difference_of[1] = int(out.size()) - 1;
    out.push_back(d);
  }
  return out;
}

}  // namespace muvla::eval
