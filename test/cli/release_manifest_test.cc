// The release manifest's schema check (cli/release_manifest.h): the repository's manifest passes,
// and each field a reader uses, broken one at a time, fails naming the run and the field.
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cli/release_manifest.h"
#include "core/error.h"
#include "core/json_file.h"
#include "../common/error_of.h"

namespace muvla::cli {
namespace {

const std::string kSha(64, 'a');

// One well-formed entry, as Release::Add writes it.
nlohmann::json Entry(const std::string& preset, const std::string& condition) {
  return {{"preset", preset},
          {"condition", condition},
          {"command", "muvla reproduce --preset p"},
          {"commit", "abc"},
          {"commits", {"abc"}},
          {"dirty", false},
          {"bytes", 10},
          {"files", {{"model.safetensors", {{"sha256", kSha}, {"bytes", 10}}}}},
          {"init", nullptr},
          {"results",
           {{"file", "results.json"},
            {"episodes_per_task", 100},
            {"success", {{"RememberColor5-VLA-v0", 0.91}}},
            {"mean_success_rate", 0.91},
            {"eval_mode", "receding"},
            {"chunk", 1}}},
          {"data", {{"tasks", {"RememberColor5-VLA-v0"}}, {"collect", nlohmann::json::object()}}},
          {"training", {{"steps", 1000}, {"batches", 8000}, {"wall_seconds", 12.5}}},
          {"auxiliary",
           {{"run", {{"perception", {"object_loss_weight"}}, {"answer", nlohmann::json::array()}}},
            {"chain",
             {{"perception", {"object_loss_weight", "heatmap_loss_weight"}},
              {"answer", {"cue_loss_weight"}}}}}}};
}

nlohmann::json Manifest() {
  nlohmann::json m = EmptyReleaseManifest();
  m["runs"]["recall/k2"] = Entry("recall", "k2");
  m["runs"]["recall/perception"] = Entry("recall", "perception");
  m["runs"]["recall/k2"]["init"] = {{"name", "recall/perception"}, {"model_sha256", kSha}};
  m["runs"]["recall/perception"]["results"] = nullptr;
  return m;
}

std::string ErrorOf(const nlohmann::json& m) {
  return testing::ErrorOf([&] { CheckReleaseManifest(m, "models/manifest.json"); });
}

TEST(ReleaseManifest, TheRepositorysManifestAndAWellFormedOnePass) {
  EXPECT_NO_THROW(LoadReleaseManifest(std::string(MUVLA_SOURCE_DIR) + "/models/manifest.json"));
  EXPECT_EQ(ErrorOf(Manifest()), "");
  EXPECT_EQ(ErrorOf(EmptyReleaseManifest()), "");
}

TEST(ReleaseManifest, EachBrokenFieldIsNamedWithItsRun) {
  struct Case {
    const char* what;
    std::function<void(nlohmann::json&)> mutate;
    std::vector<std::string> expected;  // substrings of the error
  };
  const std::vector<Case> cases = {
      {"format", [](nlohmann::json& m) { m["format"] = "x"; }, {"not a release manifest"}},
      {"version type", [](nlohmann::json& m) { m["format_version"] = "1"; },
       {"format_version", "an integer"}},
      {"version", [](nlohmann::json& m) { m["format_version"] = 2; }, {"format_version 2"}},
      {"runs", [](nlohmann::json& m) { m["runs"] = nlohmann::json::array(); }, {"'runs'"}},
      {"entry", [](nlohmann::json& m) { m["runs"]["recall/k2"] = 3; }, {"run 'recall/k2'", "not an object"}},
      {"key escapes", [](nlohmann::json& m) { m["runs"]["../etc"] = m["runs"]["recall/k2"]; },
       {"run key '../etc'"}},
      {"key has no slash", [](nlohmann::json& m) { m["runs"]["k2"] = m["runs"]["recall/k2"]; },
       {"run key 'k2'"}},
      {"key vs fields", [](nlohmann::json& m) { m["runs"]["recall/k2"]["condition"] = "k8"; },
       {"'recall/k8'", "the key says 'recall/k2'"}},
      {"preset missing", [](nlohmann::json& m) { m["runs"]["recall/k2"].erase("preset"); },
       {"run 'recall/k2'", "lacks 'preset'"}},
      {"no model", [](nlohmann::json& m) { m["runs"]["recall/k2"]["files"].erase("model.safetensors"); },
       {"lists no model.safetensors"}},
      {"file name escapes",
       [](nlohmann::json& m) { m["runs"]["recall/k2"]["files"]["../../x"] = {{"sha256", kSha}, {"bytes", 1}}; },
       {"file name '../../x'"}},
      {"sha type", [](nlohmann::json& m) { m["runs"]["recall/k2"]["files"]["model.safetensors"]["sha256"] = 5; },
       {"run 'recall/k2'", "files.model.safetensors.sha256", "sha256 (64"}},
      {"sha length",
       [](nlohmann::json& m) { m["runs"]["recall/k2"]["files"]["model.safetensors"]["sha256"] = "abc"; },
       {"files.model.safetensors.sha256"}},
      {"bytes negative", [](nlohmann::json& m) { m["runs"]["recall/k2"]["files"]["model.safetensors"]["bytes"] = -1; },
       {"files.model.safetensors.bytes", "an integer >= 0"}},
      {"init name", [](nlohmann::json& m) { m["runs"]["recall/k2"]["init"]["name"] = "perception"; },
       {"init.name", "a run key"}},
      {"init sha", [](nlohmann::json& m) { m["runs"]["recall/k2"]["init"].erase("model_sha256"); },
       {"lacks 'init.model_sha256'"}},
      {"results file", [](nlohmann::json& m) { m["runs"]["recall/k2"]["results"]["file"] = "../r.json"; },
       {"results.file", "a plain name"}},
      {"success rate", [](nlohmann::json& m) { m["runs"]["recall/k2"]["results"]["success"]["RememberColor5-VLA-v0"] = 1.5; },
       {"results.success.RememberColor5-VLA-v0", "in [0, 1]"}},
      {"episodes", [](nlohmann::json& m) { m["runs"]["recall/k2"]["results"]["episodes_per_task"] = 1.5; },
       {"results.episodes_per_task"}},
      {"tasks", [](nlohmann::json& m) { m["runs"]["recall/k2"]["data"]["tasks"] = {1}; },
       {"data.tasks", "an array of strings"}},
      {"steps", [](nlohmann::json& m) { m["runs"]["recall/k2"]["training"].erase("steps"); },
       {"lacks 'training.steps'"}},
      {"training number", [](nlohmann::json& m) { m["runs"]["recall/k2"]["training"]["wall_seconds"] = "1"; },
       {"training.wall_seconds", "a number"}},
      {"signals", [](nlohmann::json& m) { m["runs"]["recall/k2"]["auxiliary"]["chain"]["answer"] = "cue"; },
       {"auxiliary.chain.answer"}},
      {"dirty", [](nlohmann::json& m) { m["runs"]["recall/k2"]["dirty"] = "no"; }, {"'dirty'", "a boolean"}},
  };
  for (const Case& c : cases) {
    nlohmann::json m = Manifest();
    c.mutate(m);
    const std::string error = ErrorOf(m);
    ASSERT_FALSE(error.empty()) << c.what << ": accepted";
    EXPECT_NE(error.find("models/manifest.json"), std::string::npos) << c.what << ": " << error;
    for (const std::string& s : c.expected)
      EXPECT_NE(error.find(s), std::string::npos) << c.what << ": '" << s << "' not in: " << error;
  }
}

TEST(ReleaseManifest, PlainNames) {
  for (const char* ok : {"a", "model.safetensors", "..x", "rc5-k2"}) EXPECT_TRUE(IsPlainName(ok)) << ok;
  for (const std::string& bad : std::vector<std::string>{"", ".", "..", "a/b", "/", std::string("a\0b", 3)})
    EXPECT_FALSE(IsPlainName(bad)) << bad;
}

TEST(ReleaseManifest, ListsEveryRunWithItsScoresAndPrivilegedSignals) {
  EXPECT_EQ(FormatReleaseList(Manifest()["runs"]),
            "recall/k2                    step 1000   RememberColor5-VLA-v0 0.91 (100 episodes) "
            "[privileged: perception object+heatmap; answer cue]\n"
            "recall/perception            step 1000   not evaluated "
            "[privileged: perception object+heatmap; answer cue]\n");
}

}  // namespace
}  // namespace muvla::cli
