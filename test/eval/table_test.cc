// muvla table: fabricated results files -> the Table 1 layout, compared with golden Markdown and
// CSV (test/eval/testdata/table_golden.{md,csv}; regenerate with MUVLA_UPDATE_GOLDEN=1 and
// review the diff).
#include "eval/table.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <functional>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "../common/temp_dir.h"
#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "eval/splits.h"

namespace muvla::eval {
namespace {

// A fresh directory, removed when the test binary exits.
std::string TempDir(const std::string& name) { return muvla::testing::ScratchDir("table_test_" + name); }

// A results file with the given success rates (episodes_done = 10 each) and training cost.
std::string WriteResults(const std::string& path, const std::string& condition,
                         const std::map<std::string, double>& sr,
                         const nlohmann::json& cost = nullptr) {
  nlohmann::json doc;
  doc["format"] = "muvla-eval";
  doc["format_version"] = 2;
  if (!condition.empty()) doc["condition"] = condition;
  doc["episodes_per_task"] = 10;
  if (!cost.is_null()) doc["training_cost"] = cost;
  doc["tasks"] = nlohmann::json::object();
  for (const auto& [task, v] : sr) {
    doc["tasks"][task]["success_rate"] = v;
    doc["tasks"][task]["episodes_done"] = 10;
    doc["tasks"][task]["episodes"] = nlohmann::json::array();
  }
  core::WriteFileAtomic(path, doc.dump(2));
  return path;
}

std::vector<TableColumn> FabricatedColumns(const std::string& dir) {
  // R2: every training task, two matched tasks; muvla-k2: all training tasks and one novel
  // task; the third file has no condition (titled by its stem) and a task of no split
  std::vector<std::string> files = {
      WriteResults(dir + "/r2.json", "oft-episodic",
                   {{"ShellGamePush-VLA-v0", 0.9},
                    {"InterceptMedium-VLA-v0", 0.4},
                    {"TakeItBack-VLA-v0", 0.8},
                    {"RememberColor5-VLA-v0", 0.1},
                    {"RememberShapeAndColor3x3-VLA-v0", 0.2},
                    {"RememberColor3-VLA-v0", 0.3},
                    {"RememberColor9-VLA-v0", 0.0}}),
      WriteResults(dir + "/k2.json", "muvla-k2",
                   {{"ShellGamePush-VLA-v0", 0.95},
                    {"InterceptMedium-VLA-v0", 0.45},
                    {"TakeItBack-VLA-v0", 1.0},
                    {"RememberColor5-VLA-v0", 0.9},
                    {"RememberShapeAndColor3x3-VLA-v0", 0.85},
                    {"RememberShape3-VLA-v0", 0.35}},
                   {{"steps", 2000}, {"samples", 64000}, {"wall_seconds", 1570.4},
                    {"peak_rss_mib", 1536.0}}),
      WriteResults(dir + "/expert-run.json", "",
                   {{"RememberColor5-VLA-v0", 1.0}, {"DelayedCue3-v0", 1.0}}),
  };
  std::vector<TableColumn> columns;
  for (const auto& f : files) columns.push_back(LoadTableColumn(f));
  return columns;
}

void CheckGolden(const std::string& name, const std::string& actual) {
  const std::string path = std::string(MUVLA_SOURCE_DIR) + "/test/eval/testdata/" + name;
  if (std::getenv("MUVLA_UPDATE_GOLDEN")) {
    core::WriteFileAtomic(path, actual);
    return;
  }
  ASSERT_TRUE(core::FileExists(path)) << path << " missing; run with MUVLA_UPDATE_GOLDEN=1";
  EXPECT_EQ(actual, core::ReadFile(path)) << "differs from " << path;
}

TEST(TableTest, MatchesGoldenMarkdownAndCsv) {
  const std::string dir = TempDir("golden");
  std::vector<TableColumn> columns = FabricatedColumns(dir);
  const std::vector<TableRow> rows = BuildTable(&columns);
  // sources are temp paths: keep the golden files independent of them
  for (TableColumn& c : columns) c.source = std::filesystem::path(c.source).filename().string();
  CheckGolden("table_golden.md", FormatTableMarkdown(columns, rows));
  CheckGolden("table_golden.csv", FormatTableCsv(columns, rows));
}

TEST(TableTest, AveragesAndMissingCells) {
  const std::string dir = TempDir("avg");
  std::vector<TableColumn> columns = FabricatedColumns(dir);
  const std::vector<TableRow> rows = BuildTable(&columns);
  EXPECT_EQ(columns[2].title, "expert-run");  // file stem without a condition
  auto find = [&](const std::string& label) -> const TableRow& {
    for (const TableRow& r : rows)
      if (r.label == label) return r;
    ADD_FAILURE() << "no row " << label;
    return rows.front();
  };
  const TableRow& train = find("Average (5 envs)");
  EXPECT_NEAR(train.value[0], 0.48, 1e-12);
  EXPECT_NEAR(train.value[1], 0.83, 1e-12);
  EXPECT_EQ(train.count[0], 5);
  EXPECT_EQ(train.count[2], 1);  // partial: the expert file has only RememberColor5
  const TableRow& matched = find("Average (11 envs)");
  EXPECT_NEAR(matched.value[0], 0.15, 1e-12);
  EXPECT_TRUE(std::isnan(matched.value[1]));
  const TableRow& overall = find("Avg. over 23 environments");
  EXPECT_NEAR(overall.value[1], (0.95 + 0.45 + 1.0 + 0.9 + 0.85 + 0.35) / 6, 1e-12);
  EXPECT_EQ(overall.expected, 23);
  // the DelayedCue task sits in the extra group, outside the overall average
  EXPECT_EQ(find("DelayedCue3").split, "other");
  EXPECT_EQ(overall.count[2], 1);
}

TEST(TableTest, MeasuredRowsKeepOnlyWhatSomeFileHas) {
  const std::string dir = TempDir("measured");
  std::vector<TableColumn> columns = {
      LoadTableColumn(WriteResults(dir + "/a.json", "k2",
                                   {{"RememberColor5-VLA-v0", 0.9}, {"RememberShape3-VLA-v0", 0.5},
                                    {"DelayedCue3-v0", 1.0}})),
      LoadTableColumn(WriteResults(dir + "/b.json", "m0", {{"RememberColor5-VLA-v0", 0.1}}))};
  const std::vector<TableRow> rows = MeasuredRows(BuildTable(&columns));
  std::vector<std::string> labels;
  for (const TableRow& r : rows) labels.push_back(r.label);
  // the matched group has none of these tasks; the novel one has RememberShape3
  const std::vector<std::string> want = {rows[0].label,  "RememberColor5", "Average (5 envs)",
                                         rows[3].label,  "RememberShape3", "Average (7 envs)",
                                         "Avg. over 23 environments",
                                         rows[7].label,  "DelayedCue3"};
  EXPECT_EQ(labels, want);
  ASSERT_EQ(rows.size(), want.size());
  EXPECT_EQ(rows[0].kind, TableRow::kGroupTitle);
  EXPECT_EQ(rows[3].split, "novel");
  EXPECT_EQ(rows[7].split, "other");
  EXPECT_NEAR(rows[2].value[0], 0.9, 1e-12);  // averages are the full table's: 1 of 5 present
  EXPECT_EQ(rows[2].count[0], 1);
  EXPECT_EQ(rows[2].expected, 5);
  EXPECT_FALSE(AnyColumnComplete(columns));
  // a column with every environment of the table
  std::map<std::string, double> all;
  for (const TableSplit& s : TableSplits())
    for (const std::string& t : s.tasks) all[t] = 0.5;
  columns.push_back(LoadTableColumn(WriteResults(dir + "/c.json", "all", all)));
  EXPECT_TRUE(AnyColumnComplete(columns));
  // nothing measured in the table's splits: no overall row
  std::vector<TableColumn> other = {
      LoadTableColumn(WriteResults(dir + "/d.json", "x", {{"DelayedCue3-v0", 1.0}}))};
  const std::vector<TableRow> only_other = MeasuredRows(BuildTable(&other));
  ASSERT_EQ(only_other.size(), 2u);
  EXPECT_EQ(only_other[1].label, "DelayedCue3");
}

// The LIBERO-style suites: their own block (a group and average per suite, an overall average
// over the 40 tasks) after Table 1's, only when some file has one of their tasks; Table 1's
// averages do not count them.
TEST(TableTest, LiberoSuitesGetTheirOwnGroupsAndAverage) {
  const std::string dir = TempDir("libero");
  std::map<std::string, double> goal;
  for (int i = 0; i < 10; ++i) goal["LiberoGoal" + std::to_string(i) + "-v0"] = i < 8 ? 1.0 : 0.5;
  std::vector<TableColumn> columns = {
      LoadTableColumn(WriteResults(dir + "/k2.json", "muvla-k2",
                                   [&] {
                                     auto m = goal;
                                     m["LiberoSpatial3-v0"] = 0.25;
                                     m["RememberColor5-VLA-v0"] = 0.9;
                                     return m;
                                   }())),
      LoadTableColumn(WriteResults(dir + "/r2.json", "oft-episodic", goal))};
  const std::vector<TableRow> full = BuildTable(&columns);
  int libero_groups = 0;
  const TableRow* overall_t1 = nullptr;
  const TableRow* overall_libero = nullptr;
  const TableRow* goal_avg = nullptr;
  for (const TableRow& r : full) {
    if (r.kind == TableRow::kGroupTitle && r.split.rfind("libero-", 0) == 0) ++libero_groups;
    if (r.kind == TableRow::kOverall && r.split == "all") overall_t1 = &r;
    if (r.kind == TableRow::kOverall && r.split == "libero") overall_libero = &r;
    if (r.kind == TableRow::kAverage && r.split == "libero-goal") goal_avg = &r;
  }
  EXPECT_EQ(libero_groups, 4);
  ASSERT_TRUE(overall_t1 && overall_libero && goal_avg);
  EXPECT_EQ(overall_libero->label, "Avg. over 40 LIBERO-style tasks");
  EXPECT_NEAR(goal_avg->value[0], 0.9, 1e-12);  // (8 · 1 + 2 · 0.5) / 10
  EXPECT_EQ(goal_avg->count[1], 10);
  // the overall LIBERO average is over the tasks present: 10 of 40 for r2, 11 for k2
  EXPECT_NEAR(overall_libero->value[1], 0.9, 1e-12);
  EXPECT_EQ(overall_libero->count[1], 10);
  EXPECT_EQ(overall_libero->expected, 40);
  EXPECT_NEAR(overall_libero->value[0], (9.0 + 0.25) / 11, 1e-12);
  EXPECT_NEAR(overall_t1->value[0], 0.9, 1e-12);  // RememberColor5 alone, no LIBERO task
  EXPECT_TRUE(std::isnan(overall_t1->value[1]));
  // measured rows: r2-only tasks of the Goal suite, k2's Spatial task, each with its group
  std::vector<std::string> labels;
  for (const TableRow& r : MeasuredRows(full)) labels.push_back(r.label);
  const std::vector<std::string> want_head = {"Training tasks (in-distribution)", "RememberColor5",
                                              "Average (5 envs)", "Avg. over 23 environments",
                                              "LIBERO-style Spatial suite", "LiberoSpatial3",
                                              "Average (10 tasks)", "LIBERO-style Goal suite",
                                              "LiberoGoal0"};
  ASSERT_GE(labels.size(), want_head.size() + 11);
  EXPECT_EQ(std::vector<std::string>(labels.begin(), labels.begin() + want_head.size()), want_head);
  EXPECT_EQ(labels.back(), "Avg. over 40 LIBERO-style tasks");
  // LIBERO tasks alone: no Table 1 overall row
  std::vector<TableColumn> only = {LoadTableColumn(dir + "/r2.json")};
  const std::vector<TableRow> rows = MeasuredRows(BuildTable(&only));
  for (const TableRow& r : rows) EXPECT_NE(r.split, "all") << r.label;
  EXPECT_EQ(rows.front().label, "LIBERO-style Goal suite");
  EXPECT_EQ(rows.size(), 1u + 10u + 1u + 1u);
  // no LIBERO task anywhere: no LIBERO rows at all (the golden tables above)
  std::vector<TableColumn> none = {LoadTableColumn(WriteResults(dir + "/x.json", "x", {{"RememberColor5-VLA-v0", 1.0}}))};
  for (const TableRow& r : BuildTable(&none)) EXPECT_EQ(r.split.find("libero"), std::string::npos);
}

TEST(TableTest, EvaluationTimeIsTheSumOverTasks) {
  const std::string dir = TempDir("evaltime");
  const std::string path = WriteResults(dir + "/a.json", "k2",
                                        {{"RememberColor5-VLA-v0", 0.9}, {"TakeItBack-VLA-v0", 0.5}});
  nlohmann::json doc = nlohmann::json::parse(core::ReadFile(path));
  doc["tasks"]["RememberColor5-VLA-v0"]["seconds"] = 60.0;
  doc["tasks"]["TakeItBack-VLA-v0"]["seconds"] = 120.0;
  core::WriteFileAtomic(path, doc.dump());
  std::vector<TableColumn> columns = {
      LoadTableColumn(path),
      LoadTableColumn(WriteResults(dir + "/b.json", "m0", {{"RememberColor5-VLA-v0", 0.1}}))};
  EXPECT_NEAR(columns[0].eval_wall_s, 180.0, 1e-9);
  EXPECT_TRUE(std::isnan(columns[1].eval_wall_s));  // older files record no time
  const std::vector<TableRow> rows = BuildTable(&columns);
  const std::string md = FormatTableMarkdown(columns, rows);
  EXPECT_NE(md.find("evaluated in 3m00s"), std::string::npos) << md;
  EXPECT_EQ(md.find("evaluated in", md.find("- m0:")), std::string::npos) << md;
  EXPECT_NE(FormatTableCsv(columns, rows).find("\ncost,cost,eval_wall_s,180.0,\n"), std::string::npos)
      << FormatTableCsv(columns, rows);
}

TEST(TableTest, DuplicateTitlesAreNumbered) {
  const std::string dir = TempDir("dup");
  std::vector<TableColumn> columns = {
      LoadTableColumn(WriteResults(dir + "/a.json", "k2", {{"TakeItBack-VLA-v0", 1.0}})),
      LoadTableColumn(WriteResults(dir + "/b.json", "k2", {{"TakeItBack-VLA-v0", 0.5}}))};
  BuildTable(&columns);
  EXPECT_EQ(columns[0].title, "k2");
  EXPECT_EQ(columns[1].title, "k2 #2");
}

// A field of the wrong type is an error naming the file and the field (a null "format" once
// escaped as a bare nlohmann type error: found by fuzz/results_fuzz.cc).
TEST(TableTest, WrongFieldTypesNameTheFileAndTheField) {
  const std::string dir = TempDir("types");
  const std::string path = WriteResults(dir + "/r.json", "k2", {{"RememberColor5-VLA-v0", 0.5}});
  const nlohmann::json good = core::ReadJsonFile(path);
  const auto error_with = [&](const std::function<void(nlohmann::json&)>& edit) {
    nlohmann::json doc = good;
    edit(doc);
    core::WriteFileAtomic(path, doc.dump());
    try {
      LoadTableColumn(path);
    } catch (const core::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::string e = error_with([](nlohmann::json& d) { d["format"] = nullptr; });
  EXPECT_NE(e.find(path + ": field 'format' must be a string, got null"), std::string::npos) << e;
  e = error_with([](nlohmann::json& d) { d["condition"] = 3; });
  EXPECT_NE(e.find("field 'condition' must be a string"), std::string::npos) << e;
  e = error_with([](nlohmann::json& d) { d["tasks"]["RememberColor5-VLA-v0"]["episodes_done"] = "10"; });
  EXPECT_NE(e.find(path + ": task 'RememberColor5-VLA-v0': field 'episodes_done' must be an integer"),
            std::string::npos) << e;
  e = error_with([](nlohmann::json& d) { d["training_cost"] = {{"wall_seconds", "slow"}}; });
  EXPECT_NE(e.find("training_cost: field 'wall_seconds' must be a number"), std::string::npos) << e;
}

TEST(TableTest, RejectsFilesThatAreNotResults) {
  const std::string dir = TempDir("bad");
  core::WriteFileAtomic(dir + "/x.json", "{\"format\": \"muvla-checkpoint\"}");
  core::WriteFileAtomic(dir + "/y.json", "not json");
  EXPECT_THROW(LoadTableColumn(dir + "/x.json"), core::Error);
  EXPECT_THROW(LoadTableColumn(dir + "/y.json"), core::Error);
  EXPECT_THROW(LoadTableColumn(dir + "/absent.json"), core::Error);
  std::vector<TableColumn> none;
  EXPECT_THROW(BuildTable(&none), core::Error);
}

}  // namespace
}  // namespace muvla::eval
