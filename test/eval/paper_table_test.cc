// The paper's Table 1 as data (docs/data/paper/table1.json) and `muvla table --paper`: the file
// loads under its checks (every printed average within rounding of its cells, except the
// paper's own listed inconsistencies), bad files are refused naming the column and the entry,
// and the paper's values and ours − paper sit beside each of our conditions.
#include "eval/paper_table.h"

#include <cmath>
#include <functional>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "../common/temp_dir.h"
#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "eval/splits.h"
#include "eval/table.h"

namespace muvla::eval {
namespace {

const std::string kPaperFile = std::string(MUVLA_SOURCE_DIR) + "/docs/data/paper/table1.json";

const TableRow& Row(const std::vector<TableRow>& rows, const std::string& label) {
  for (const TableRow& r : rows)
    if (r.label == label) return r;
  ADD_FAILURE() << "no row " << label;
  return rows.front();
}

TEST(PaperTableTest, ThePaperFileLoadsWithItsColumnsAndValues) {
  const PaperTable t = LoadPaperTable(kPaperFile);
  ASSERT_EQ(t.columns.size(), 11u);
  const std::vector<std::string> ids = {"pi05", "oft", "oft-episodic", "muvla-m1-k8", "muvla-k8",
                                        "muvla-k2", "muvla-k1", "muvla-ema", "muvla-ema-full-mask",
                                        "muvla-k8-rc5-only", "oft-first-frame"};
  for (size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(t.columns[i].id, ids[i]);
  // spot checks against the paper's text (Table 1 and the quotes)
  const PaperColumn* k2 = t.Find("muvla-k2");
  ASSERT_NE(k2, nullptr);
  EXPECT_EQ(k2->sr.size(), 23u);
  EXPECT_DOUBLE_EQ(k2->sr.at("ShellGamePush-VLA-v0"), 0.95);
  EXPECT_DOUBLE_EQ(k2->sr.at("RememberShapeAndColor3x3-VLA-v0"), 0.86);
  EXPECT_DOUBLE_EQ(k2->averages.at("train"), 0.84);
  EXPECT_DOUBLE_EQ(k2->averages.at("matched"), 0.23);
  EXPECT_DOUBLE_EQ(t.Find("oft-episodic")->averages.at("train"), 0.48);
  EXPECT_DOUBLE_EQ(t.Find("oft-episodic")->sr.at("TakeItBack-VLA-v0"), 0.87);
  EXPECT_DOUBLE_EQ(t.Find("oft-first-frame")->averages.at("all"), 0.36);
  EXPECT_EQ(t.Find("pi05")->averages_not_cell_means,
            (std::vector<std::string>{"train", "novel", "all"}));
  EXPECT_EQ(t.Find("nope"), nullptr);
}

// One broken entry at a time: each is refused with a message that names the column and entry.
TEST(PaperTableTest, BadFilesAreRefusedNamingTheEntry) {
  const std::string dir = muvla::testing::ScratchDir("paper_table_bad");
  const nlohmann::json good = core::ReadJsonFile(kPaperFile);
  const auto error_with = [&](const std::function<void(nlohmann::json&)>& edit) {
    nlohmann::json doc = good;
    edit(doc);
    const std::string path = dir + "/t.json";
    core::WriteFileAtomic(path, doc.dump());
    try {
      LoadPaperTable(path);
    } catch (const core::Error& e) {
      return std::string(e.what());
    }
    return std::string("(loaded)");
  };
  const auto k2 = [](nlohmann::json& d) -> nlohmann::json& { return d["columns"][5]; };
  EXPECT_NE(
      error_with([](nlohmann::json& d) { d["format"] = "muvla-eval"; }).find("not a paper table"),
      std::string::npos);
  EXPECT_NE(error_with([&](nlohmann::json& d) { k2(d)["success_rate"].erase("TakeItBack-VLA-v0"); })
                .find("column 'muvla-k2': success_rate lacks TakeItBack-VLA-v0"),
            std::string::npos);
  EXPECT_NE(error_with([&](nlohmann::json& d) { k2(d)["success_rate"]["TakeItBack-VLA-v0"] = 1.5; })
                .find("success_rate of TakeItBack-VLA-v0 must be a number in [0, 1]"),
            std::string::npos);
  EXPECT_NE(error_with([&](nlohmann::json& d) { k2(d)["success_rate"]["Nope-VLA-v0"] = 0.5; })
                .find("names 'Nope-VLA-v0'"),
            std::string::npos);
  // a transcription error: one cell off by 0.2 moves the training average by 0.04
  const std::string typo =
      error_with([&](nlohmann::json& d) { k2(d)["success_rate"]["TakeItBack-VLA-v0"] = 0.79; });
  EXPECT_NE(typo.find("averages.train is 0.84 but its 5 cells average 0.8000"), std::string::npos)
      << typo;
  EXPECT_NE(error_with([&](nlohmann::json& d) { k2(d)["averages_not_cell_means"] = {"train"}; })
                .find("whose printed 0.84 is the mean of its cells"),
            std::string::npos);
  EXPECT_NE(error_with([&](nlohmann::json& d) { k2(d)["averages"].erase("novel"); })
                .find("averages lacks 'novel'"),
            std::string::npos);
  EXPECT_NE(error_with([&](nlohmann::json& d) { d["columns"][4]["id"] = "muvla-k2"; })
                .find("column 'muvla-k2': the id appears twice"),
            std::string::npos);
  EXPECT_NE(error_with([&](nlohmann::json& d) { k2(d)["title"] = 3; }).find("title"),
            std::string::npos);
  EXPECT_NE(error_with([](nlohmann::json& d) { d["columns"] = nlohmann::json::array(); })
                .find("'columns' must be a non-empty array"),
            std::string::npos);
}

// Ours beside the paper: for each of our conditions the paper has, its column and ours − paper,
// checked cell by cell against the two inputs; averages of a partial column have no difference.
TEST(PaperTableTest, DifferencesSitBesideEachConditionThePaperHas) {
  const std::string dir = muvla::testing::ScratchDir("paper_table_beside");
  const PaperTable paper = LoadPaperTable(kPaperFile);
  // ours: muvla-k2 on the five training tasks; "m0" is not a paper condition
  nlohmann::json doc = {{"format", "muvla-eval"}, {"condition", "muvla-k2"},
                        {"episodes_per_task", 10}};
  const std::map<std::string, double> ours = {{"ShellGamePush-VLA-v0", 0.5},
                                              {"InterceptMedium-VLA-v0", 0.3},
                                              {"TakeItBack-VLA-v0", 1.0},
                                              {"RememberColor5-VLA-v0", 0.9},
                                              {"RememberShapeAndColor3x3-VLA-v0", 0.6},
                                              {"RememberColor3-VLA-v0", 0.7}};
  for (const auto& [task, v] : ours)
    doc["tasks"][task] = {{"success_rate", v}, {"episodes_done", 10}};
  core::WriteFileAtomic(dir + "/k2.json", doc.dump());
  doc["condition"] = "m0";
  core::WriteFileAtomic(dir + "/m0.json", doc.dump());
  std::vector<TableColumn> columns = WithPaperColumns(
      {LoadTableColumn(dir + "/k2.json"), LoadTableColumn(dir + "/m0.json")}, paper, "paper.json");
  ASSERT_EQ(columns.size(), 4u);
  EXPECT_EQ(columns[1].title, "muvla-k2 (paper)");
  EXPECT_EQ(columns[2].title, "Δ muvla-k2");
  EXPECT_EQ(columns[3].title, "m0");
  const std::vector<TableRow> rows = BuildTable(&columns);
  double worst = 0;
  for (const auto& [task, v] : ours) {
    const TableRow& r = Row(rows, DisplayName(task));
    const double want = v - paper.Find("muvla-k2")->sr.at(task);
    worst = std::max(worst, std::fabs(r.value[2] - want));
    EXPECT_DOUBLE_EQ(r.value[1], paper.Find("muvla-k2")->sr.at(task)) << task;
  }
  EXPECT_LT(worst, 1e-12) << "worst difference error " << worst;
  EXPECT_TRUE(std::isnan(Row(rows, "ShellGameTouch").value[2]));  // ours lacks it
  EXPECT_DOUBLE_EQ(Row(rows, "ShellGameTouch").value[1], 0.0);
  const TableRow& train = Row(rows, "Average (5 envs)");
  EXPECT_NEAR(train.value[2], (0.5 + 0.3 + 1.0 + 0.9 + 0.6) / 5 - 0.84, 1e-12);
  EXPECT_EQ(train.count[1], 5);
  // our matched average holds 1 of 11 environments: no difference against the paper's 0.23
  const TableRow& matched = Row(rows, "Average (11 envs)");
  EXPECT_DOUBLE_EQ(matched.value[1], 0.23);
  EXPECT_TRUE(std::isnan(matched.value[2]));
  // --measured keeps the rows our results have, not every row the paper has
  const std::vector<TableRow> measured = MeasuredRows(rows, &columns);
  for (const TableRow& r : measured)
    EXPECT_TRUE(r.kind != TableRow::kTask || ours.count(r.label + "-VLA-v0")) << r.label;
  const std::string md = FormatTableMarkdown(columns, MeasuredRows(rows, &columns));
  EXPECT_NE(md.find("| ShellGamePush | 0.50 | 0.95 | -0.45 | 0.50 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| TakeItBack | 1.00 | 0.99 | +0.01 | 1.00 |"), std::string::npos) << md;
  EXPECT_NE(md.find("- muvla-k2 (paper): the paper's \"μVLA m = 64, K = 2 (the paper's best)\" "
                    "(paper.json)"),
            std::string::npos)
      << md;
}

// Without results, the paper's table alone, its averages as printed (π0.5's overall average is
// 0.10 in the paper though its cells average 0.122).
TEST(PaperTableTest, AloneItIsThePaperTableAsPrinted) {
  const PaperTable paper = LoadPaperTable(kPaperFile);
  std::vector<TableColumn> columns = WithPaperColumns({}, paper);
  ASSERT_EQ(columns.size(), paper.columns.size());
  const std::vector<TableRow> rows = BuildTable(&columns);
  const TableRow& overall = Row(rows, "Avg. over 23 environments");
  EXPECT_DOUBLE_EQ(overall.value[0], 0.10);
  EXPECT_DOUBLE_EQ(overall.value[5], 0.34);
  EXPECT_EQ(overall.count[0], 23);
  EXPECT_DOUBLE_EQ(Row(rows, "RememberColor5").value[5], 0.93);
}

}  // namespace
}  // namespace muvla::eval
