#include "eval/table.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "core/progress.h"
#include "eval/benchmark.h"
#include "eval/splits.h"

namespace muvla::eval {

namespace {

// A LIBERO-style suite's group title ("libero-goal" -> "LIBERO-style Goal suite").
std::string SuiteTitle(const std::string& suite) {
  std::string name = suite.substr(suite.find('-') + 1);
  name[0] = char(std::toupper(static_cast<unsigned char>(name[0])));
  return "LIBERO-style " + name + " suite";
}


constexpr double kMissing = std::numeric_limits<double>::quiet_NaN();

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// Mean of the present values of `rows` per column (NaN where none), with the counts; a paper
// column's printed average of `split` instead.
void Average(const std::vector<TableRow>& task_rows, const std::vector<TableColumn>& columns,
             const std::string& split, TableRow* out) {
  out->value.assign(columns.size(), kMissing);
  out->count.assign(columns.size(), 0);
  out->expected = int(task_rows.size());
  for (size_t c = 0; c < columns.size(); ++c) {
    const auto printed = columns[c].printed_averages.find(split);
    if (printed != columns[c].printed_averages.end()) {
      out->value[c] = printed->second;
      out->count[c] = out->expected;
      continue;
    }
    double sum = 0;
    int n = 0;
    for (const TableRow& r : task_rows) {
      if (std::isnan(r.value[c])) continue;
      sum += r.value[c];
      ++n;
    }
    out->count[c] = n;
    if (n > 0) out->value[c] = sum / n;
  }
}

}  // namespace

namespace {

// doc[key] as a T (its type checked, core::ReadJsonField), or `fallback` when absent.
template <class T>
T Field(const nlohmann::json& doc, const std::string& key, T fallback, const std::string& where) {
  core::ReadJsonField(doc, key, fallback, where);
  return fallback;
}

}  // namespace

TableColumn LoadTableColumn(const std::string& path) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(core::ReadFile(path));
  } catch (const nlohmann::json::exception& e) {
    MUVLA_FAIL("{}: not a results file: invalid JSON ({})", path, e.what());
  }
  // every field is type-checked: a wrong type is an error naming the file and the field
  // (a null "format" once escaped as a bare JSON type error, found by fuzz/results_fuzz.cc)
  MUVLA_CHECK(doc.is_object() && Field<std::string>(doc, "format", "", path) == "muvla-eval",
              "{}: not a results file: 'format' is not \"muvla-eval\" (write one with `muvla eval "
              "--out FILE`)",
              path);
  MUVLA_CHECK(doc.contains("tasks") && doc["tasks"].is_object(), "{}: results file has no 'tasks'",
              path);
  TableColumn col;
  col.source = path;
  col.title = Field<std::string>(doc, "condition", "", path);
  if (col.title.empty()) col.title = std::filesystem::path(path).stem().string();
  col.condition = col.title;
  // validation-range results (muvla eval --validation) never pass for protocol numbers
  if (Field<uint64_t>(doc, "seed_base", kEvalSeedBase, path) != kEvalSeedBase)
    col.title += " (validation seeds)";
  col.episodes = Field<int>(doc, "episodes_per_task", 0, path);
  for (const auto& [task, t] : doc["tasks"].items()) {
    const std::string where = fmt::format("{}: task '{}'", path, task);
    MUVLA_CHECK(t.is_object() && t.contains("success_rate") && t["success_rate"].is_number(),
                "{} has no numeric 'success_rate'", where);
    const int done = Field<int>(t, "episodes_done", 0, where);
    if (done == 0) continue;  // nothing measured yet: a missing cell, not 0
    col.sr[task] = Field<double>(t, "success_rate", 0.0, where);
    col.episodes_done[task] = done;
    if (t.contains("seconds"))
      col.eval_wall_s = (std::isnan(col.eval_wall_s) ? 0.0 : col.eval_wall_s) +
                        Field<double>(t, "seconds", 0.0, where);
  }
  const nlohmann::json cost = doc.value("training_cost", nlohmann::json());
  if (cost.is_object()) {
    const std::string where = path + ": training_cost";
    col.train_wall_s = Field<double>(cost, "wall_seconds", kMissing, where);
    col.peak_rss_mib = Field<double>(cost, "peak_rss_mib", kMissing, where);
    col.train_steps = Field<int64_t>(cost, "steps", -1, where);
    col.train_samples = Field<int64_t>(cost, "samples", -1, where);
  }
  return col;
}

std::vector<TableRow> BuildTable(std::vector<TableColumn>* columns) {
  MUVLA_CHECK(columns != nullptr && !columns->empty(), "BuildTable: no results files");
  const size_t n = columns->size();
  std::map<std::string, int> seen;
  for (TableColumn& c : *columns) {
    const int k = ++seen[c.title];
    if (k > 1) c.title += fmt::format(" #{}", k);
  }
  auto task_row = [&](const std::string& split, const std::string& task) {
    TableRow r;
    r.kind = TableRow::kTask;
    r.split = split;
    r.label = DisplayName(task);
    r.value.assign(n, kMissing);
    for (size_t c = 0; c < n; ++c) {
      auto it = (*columns)[c].sr.find(task);
      if (it != (*columns)[c].sr.end()) r.value[c] = it->second;
    }
    return r;
  };

  std::vector<TableRow> rows, all_tasks;
  std::set<std::string> in_split;
  for (const TableSplit& s : TableSplits()) {
    rows.push_back({TableRow::kGroupTitle, s.id, s.title, {}, {}, 0});
    std::vector<TableRow> group;
    for (const std::string& task : s.tasks) {
      in_split.insert(task);
      group.push_back(task_row(s.id, task));
    }
    rows.insert(rows.end(), group.begin(), group.end());
    all_tasks.insert(all_tasks.end(), group.begin(), group.end());
    TableRow avg;
    avg.kind = TableRow::kAverage;
    avg.split = s.id;
    avg.label = fmt::format("Average ({} envs)", s.tasks.size());
    Average(group, *columns, s.id, &avg);
    rows.push_back(avg);
  }
  TableRow overall;
  overall.kind = TableRow::kOverall;
  overall.split = "all";
  overall.label = fmt::format("Avg. over {} environments", all_tasks.size());
  Average(all_tasks, *columns, "all", &overall);
  rows.push_back(overall);

  // the LIBERO-style suites, when some column has one of their tasks: a group per suite and
  // their own overall average (not part of Table 1's)
  const std::vector<std::string> libero = SuiteTasks("libero");
  const bool any_libero = std::any_of(columns->begin(), columns->end(), [&](const TableColumn& c) {
    return std::any_of(libero.begin(), libero.end(), [&](const std::string& t) { return c.sr.count(t) > 0; });
  });
  if (any_libero) {
    std::vector<TableRow> suite_tasks;
    for (const char* suite : {"libero-spatial", "libero-object", "libero-goal", "libero-long"}) {
      const std::vector<std::string> tasks = SuiteTasks(suite);
      rows.push_back({TableRow::kGroupTitle, suite, SuiteTitle(suite), {}, {}, 0});
      std::vector<TableRow> group;
      for (const std::string& task : tasks) {
        in_split.insert(task);
        group.push_back(task_row(suite, task));
      }
      rows.insert(rows.end(), group.begin(), group.end());
      suite_tasks.insert(suite_tasks.end(), group.begin(), group.end());
      TableRow avg;
      avg.kind = TableRow::kAverage;
      avg.split = suite;
      avg.label = fmt::format("Average ({} tasks)", tasks.size());
      Average(group, *columns, suite, &avg);
      rows.push_back(avg);
    }
    TableRow all;
    all.kind = TableRow::kOverall;
    all.split = "libero";
    all.label = fmt::format("Avg. over {} LIBERO-style tasks", suite_tasks.size());
    Average(suite_tasks, *columns, "libero", &all);
    rows.push_back(all);
  }

  // tasks of no split, in first-seen order over the columns
  std::vector<std::string> other;
  for (const TableColumn& c : *columns) {
    for (const auto& [task, sr] : c.sr) {
      if (in_split.count(task) || !SplitOfTask(task).empty()) continue;
      if (std::find(other.begin(), other.end(), task) == other.end()) other.push_back(task);
    }
  }
  if (!other.empty()) {
    rows.push_back(
        {TableRow::kGroupTitle, "other", "Other tasks (not in the paper's table)", {}, {}, 0});
    for (const std::string& task : other) rows.push_back(task_row("other", task));
  }
  for (size_t d = 0; d < n; ++d) {
    const TableColumn& col = (*columns)[d];
    if (col.kind != TableColumn::Kind::kDifference) continue;
    const int a = col.difference_of[0], b = col.difference_of[1];
    MUVLA_CHECK(a >= 0 && b >= 0 && size_t(a) < n && size_t(b) < n && size_t(a) != d &&
                    size_t(b) != d,
                "BuildTable: the difference column '{}' names columns {} and {} of {}", col.title,
                a, b, n);
    for (TableRow& r : rows) {
      if (r.kind == TableRow::kGroupTitle) continue;
      const bool whole = r.count.empty() || r.count[a] == r.expected;
      if (!std::isnan(r.value[a]) && !std::isnan(r.value[b]) && whole)
        r.value[d] = r.value[a] - r.value[b];
      if (!r.count.empty()) r.count[d] = std::isnan(r.value[d]) ? 0 : r.count[a];
    }
  }
  return rows;
}

std::vector<TableRow> MeasuredRows(const std::vector<TableRow>& rows,
                                   const std::vector<TableColumn>* columns) {
  auto measured = [columns](const TableRow& r) {
    for (size_t c = 0; c < r.value.size(); ++c)
      if (!std::isnan(r.value[c]) &&
          (columns == nullptr || (*columns)[c].kind == TableColumn::Kind::kResults))
        return true;
    return false;
  };
  // an overall average closes the block of groups before it (Table 1's, the LIBERO suites')
  std::vector<TableRow> out;
  bool any_task = false;  // in the current block
  for (size_t i = 0; i < rows.size(); ++i) {
    const TableRow& r = rows[i];
    if (r.kind == TableRow::kTask) {
      if (measured(r)) out.push_back(r);
      any_task = any_task || (measured(r) && r.split != "other");
    } else if (r.kind == TableRow::kGroupTitle) {
      // kept when one of the group's task rows (up to the next title or average) is
      bool keep = false;
      for (size_t j = i + 1; j < rows.size() && rows[j].kind == TableRow::kTask; ++j)
        keep = keep || measured(rows[j]);
      if (keep) out.push_back(r);
    } else if (r.kind == TableRow::kAverage) {
      if (!out.empty() && out.back().kind == TableRow::kTask && out.back().split == r.split)
        out.push_back(r);
    } else {  // the overall average, kept when a task of its block is
      if (any_task) out.push_back(r);
      any_task = false;
    }
  }
  return out;
}

bool AnyColumnComplete(const std::vector<TableColumn>& columns) {
  return std::any_of(columns.begin(), columns.end(), [](const TableColumn& c) {
    for (const TableSplit& s : TableSplits())
      for (const std::string& task : s.tasks)
        if (c.sr.count(task) == 0) return false;
    return true;
  });
}

std::string FormatTableMarkdown(const std::vector<TableColumn>& columns,
                                const std::vector<TableRow>& rows) {
  std::string out = "| Environment |";
  for (const TableColumn& c : columns) out += " " + c.title + " |";
  out += "\n|---|";
  for (size_t c = 0; c < columns.size(); ++c) out += "---:|";
  out += "\n";
  for (const TableRow& r : rows) {
    if (r.kind == TableRow::kGroupTitle) {
      out += "| *" + r.label + "* |";
      for (size_t c = 0; c < columns.size(); ++c) out += " |";
      out += "\n";
      continue;
    }
    const bool bold = r.kind != TableRow::kTask;
    out += bold ? "| **" + r.label + "** |" : "| " + r.label + " |";
    for (size_t c = 0; c < columns.size(); ++c) {
      std::string cell = "–";
      if (!std::isnan(r.value[c])) {
        cell = fmt::format("{:.2f}", r.value[c]);
        if (columns[c].kind == TableColumn::Kind::kDifference) {  // signed, but not a zero
          cell = fmt::format("{:+.2f}", r.value[c]);
          if (cell == "+0.00" || cell == "-0.00") cell = "0.00";
        }
        if (bold) {
          cell = "**" + cell + "**";
          if (r.count[c] < r.expected) cell += fmt::format(" ({}/{})", r.count[c], r.expected);
        }
      }
      out += " " + cell + " |";
    }
    out += "\n";
  }
  out += "\n";
  for (const TableColumn& c : columns) {
    if (c.kind == TableColumn::Kind::kDifference) continue;
    if (c.kind == TableColumn::Kind::kPaper) {
      out += fmt::format("- {}: {} ({})\n", c.title, c.note, c.source);
      continue;
    }
    out += fmt::format("- {}: {} ({} episode{} per task)", c.title, c.source, c.episodes,
                       c.episodes == 1 ? "" : "s");
    if (!std::isnan(c.train_wall_s))
      out += fmt::format("; trained {} steps ({} samples) in {}, peak memory {:.2f} GiB",
                         c.train_steps, c.train_samples, core::FormatDuration(c.train_wall_s),
                         c.peak_rss_mib / 1024.0);
    if (!std::isnan(c.eval_wall_s))
      out += fmt::format("; evaluated in {}", core::FormatDuration(c.eval_wall_s));
    out += "\n";
  }
  return out;
}

std::string FormatTableCsv(const std::vector<TableColumn>& columns,
                           const std::vector<TableRow>& rows) {
  std::string out = "split,kind,environment";
  for (const TableColumn& c : columns) out += "," + CsvField(c.title);
  out += "\n";
  for (const TableRow& r : rows) {
    if (r.kind == TableRow::kGroupTitle) continue;
    const char* kind = r.kind == TableRow::kTask      ? "task"
                       : r.kind == TableRow::kAverage ? "average"
                                                      : "overall";
    out += r.split + "," + kind + "," + CsvField(r.label);
    for (size_t c = 0; c < columns.size(); ++c) {
      out += ",";
      if (!std::isnan(r.value[c])) out += fmt::format("{:.4f}", r.value[c]);
    }
    out += "\n";
  }
  // one "cost,cost,<name>" row per measure, written when some column has it (`has`)
  auto cost_row = [&](const char* name, auto has, auto value) {
    if (std::none_of(columns.begin(), columns.end(), has)) return;
    out += std::string("cost,cost,") + name;
    for (const TableColumn& c : columns) {
      out += ",";
      if (has(c)) out += value(c);
    }
    out += "\n";
  };
  const auto trained = [](const TableColumn& c) { return !std::isnan(c.train_wall_s); };
  cost_row("train_wall_s", trained, [](const TableColumn& c) { return fmt::format("{:.1f}", c.train_wall_s); });
  cost_row("peak_rss_mib", trained, [](const TableColumn& c) { return fmt::format("{:.1f}", c.peak_rss_mib); });
  cost_row("train_samples", trained, [](const TableColumn& c) { return std::to_string(c.train_samples); });
  cost_row("eval_wall_s", [](const TableColumn& c) { return !std::isnan(c.eval_wall_s); },
           [](const TableColumn& c) { return fmt::format("{:.1f}", c.eval_wall_s); });
  return out;
}

}  // namespace muvla::eval
