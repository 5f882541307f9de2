// LoadPreset's [conditions.X] keys (src/cli/preset.cc): `extends` takes another condition's (or
// a template table's) run file, init, eval and eval_tasks unless given, and its set before the
// condition's own; the preset's [train] set comes first and --set last. Bad extends chains fail
// naming the condition.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cli/preset.h"
#include "core/error.h"

namespace muvla::cli {
namespace {

namespace fs = std::filesystem;

class PresetFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("muvla_preset_test_" + std::to_string(getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A preset in the temporary directory whose run files are the repository's configs/ (@SRC@:
  // the source directory).
  std::string Write(std::string conditions_and_tables) {
    for (size_t at; (at = conditions_and_tables.find("@SRC@")) != std::string::npos;)
      conditions_and_tables.replace(at, 5, MUVLA_SOURCE_DIR);
    const std::string path = (dir_ / "p.toml").string();
    std::ofstream(path) << "[collect]\ntasks = [\"DelayedCue3-v0\"]\n[train]\nconfig_dir = \""
                        << MUVLA_SOURCE_DIR << "/configs\"\nset = [\"train.log_every=7\"]\n"
                        << conditions_and_tables << "\n[eval]\ntasks = [\"DelayedCue3-v0\"]\n";
    return path;
  }
  Preset Load(const std::string& path, std::vector<std::string> set = {}) {
    PresetRequest r;
    r.preset = path;
    r.set = std::move(set);
    return LoadPreset(r);
  }
  std::string Error(const std::string& path) {
    try {
      Load(path);
    } catch (const core::Error& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};

const std::string kChain = R"(conditions = ["a", "b", "c"]
[conditions.base]
config = "@SRC@/configs/synthetic-k2.toml"
set = ["train.steps=5"]
[conditions.a]
extends = "base"
set = ["train.lr=1e-3"]
eval = false
[conditions.b]
extends = "a"
init = "a"
set = ["train.steps=9"]
eval = true
eval_tasks = ["DelayedCue3-v0"]
[conditions.c]
extends = "b"
config = "@SRC@/configs/synthetic-m0.toml"
)";

TEST_F(PresetFile, ExtendsTakesTheParentsKeysAndPutsItsSetFirst) {
  const Preset p = Load(Write(kChain), {"train.batch=3"});
  ASSERT_EQ(p.conditions.size(), 3u);  // the template `base` is not a condition
  const Condition& a = p.conditions[0];
  const Condition& b = p.conditions[1];
  const Condition& c = p.conditions[2];
  EXPECT_EQ(fs::path(a.config).filename(), "synthetic-k2.toml");
  EXPECT_EQ(a.set, (std::vector<std::string>{"train.log_every=7", "train.steps=5", "train.lr=1e-3",
                                              "train.batch=3"}));
  EXPECT_FALSE(a.evaluate);
  EXPECT_TRUE(a.init.empty());
  EXPECT_EQ(fs::path(b.config).filename(), "synthetic-k2.toml");
  EXPECT_EQ(b.init, "a");
  EXPECT_TRUE(b.evaluate);
  EXPECT_EQ(b.set, (std::vector<std::string>{"train.log_every=7", "train.steps=5", "train.lr=1e-3",
                                              "train.steps=9", "train.batch=3"}));
  EXPECT_EQ(fs::path(c.config).filename(), "synthetic-m0.toml");  // its own run file wins
  EXPECT_EQ(c.init, "a");
  EXPECT_TRUE(c.evaluate);
  EXPECT_EQ(c.eval_tasks, std::vector<std::string>{"DelayedCue3-v0"});
  EXPECT_EQ(c.set, b.set);
}

TEST_F(PresetFile, WithoutExtendsAConditionIsItsRunFileNamedAfterIt) {
  const Preset p = Load(Write("conditions = [\"synthetic-k2\"]\n"));
  ASSERT_EQ(p.conditions.size(), 1u);
  EXPECT_EQ(fs::path(p.conditions[0].config).filename(), "synthetic-k2.toml");
  EXPECT_EQ(p.conditions[0].set, std::vector<std::string>{"train.log_every=7"});
  EXPECT_TRUE(p.conditions[0].evaluate);
}

TEST_F(PresetFile, AnExtendsCycleFailsNamingTheWay) {
  const std::string e = Error(Write(R"(conditions = ["a"]
[conditions.a]
extends = "b"
[conditions.b]
extends = "a"
)"));
  EXPECT_NE(e.find("[conditions.b] extends = 'a' comes back to itself (a -> b -> a)"),
            std::string::npos)
      << e;
}

TEST_F(PresetFile, ExtendingAnUnknownTableFails) {
  const std::string e = Error(Write(R"(conditions = ["a"]
[conditions.a]
extends = "nope"
)"));
  EXPECT_NE(e.find("[conditions.a] extends = 'nope', which has no [conditions.nope] table"),
            std::string::npos)
      << e;
}

TEST_F(PresetFile, ATyposKeyInATemplateIsStillAnError) {
  std::string text = kChain;
  text.replace(text.find("set = [\"train.steps=5\"]"), 3, "sett");
  const std::string e = Error(Write(text));
  EXPECT_NE(e.find("conditions.base.sett"), std::string::npos) << e;
}

// [table] paper is relative to the preset file and must exist
TEST_F(PresetFile, ThePapersTableIsFoundBesideThePreset) {
  EXPECT_TRUE(Load(Write("conditions = [\"synthetic-k2\"]\n")).table_paper.empty());
  fs::create_directories(dir_ / "paper");
  std::ofstream(dir_ / "paper" / "t.json") << "{}";
  const Preset p =
      Load(Write("conditions = [\"synthetic-k2\"]\n[table]\npaper = \"paper/t.json\"\n"));
  EXPECT_EQ(p.table_paper, (dir_ / "paper" / "t.json").string());
  const std::string e =
      Error(Write("conditions = [\"synthetic-k2\"]\n[table]\npaper = \"paper/none.json\"\n"));
  EXPECT_NE(e.find("[table] paper = 'paper/none.json': " + (dir_ / "paper" / "none.json").string() +
                   " does not exist"),
            std::string::npos)
      << e;
}

TEST_F(PresetFile, AnUnusedTemplateIsAnError) {
  const std::string e = Error(Write("conditions = [\"synthetic-k2\"]\n[conditions.spare]\n"
                                    "set = [\"train.steps=5\"]\n"));
  EXPECT_NE(e.find("conditions.spare.set"), std::string::npos) << e;
}

}  // namespace
}  // namespace muvla::cli
