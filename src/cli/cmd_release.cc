// muvla release --preset P --from DIR [--conditions a,b] [--models models] [--replace]
//   Copies the finished runs of `muvla reproduce --preset P --out DIR` (every condition of the
//   preset that DIR trained, or the chosen ones and the chains they start from) into the
//   release, in chain order, with their results, and adds their manifest entries.
// muvla release --check [--models models] [--no-query]
//   Checks the release: hashes, sizes, results against the manifest, init chains, and that
//   every model loads and answers one query with a finite action. Exit 1 naming each problem.
// muvla release --list [--models models]
//   One line per released run: name, step, scores, and the privileged auxiliary signals its
//   chain trained with (perception: object places, heatmaps; answer: the cue, the goal).
// Layout and manifest: cli/release.h, docs/FORMATS.md "Released runs".
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cli/commands.h"
#include "cli/preset.h"
#include "cli/release.h"
#include "core/error.h"
#include "core/files.h"
#include "core/progress.h"
#include "train/checkpoint.h"

namespace muvla::cli {

namespace {

struct ReleaseArgs {
  PresetRequest preset;
  std::string from;
  std::string models = "models";
  bool replace = false;
  bool check = false;
  bool no_query = false;
  bool list = false;
};

void RunRelease(const ReleaseArgs& args) {
  Release release = Release::Load(args.models);
  if (args.list) {
    std::fputs(FormatReleaseList(release.runs()).c_str(), stdout);
    return;
  }
  if (args.check) {
    const auto start = std::chrono::steady_clock::now();
    const ReleaseCheck check = CheckRelease(release, !args.no_query);
    const double sec =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    for (const std::string& p : check.problems) std::fprintf(stderr, "release: %s\n", p.c_str());
    MUVLA_CHECK(check.problems.empty(), "release {}: {} problem{} in {} run{}", args.models,
                check.problems.size(), check.problems.size() == 1 ? "" : "s", check.runs,
                check.runs == 1 ? "" : "s");
    std::printf("release %s: %d run%s, hashes, sizes, results and inits agree with the manifest; "
                "%d model%s answered a query (%s)\n",
                args.models.c_str(), check.runs, check.runs == 1 ? "" : "s", check.queried,
                check.queried == 1 ? "" : "s", core::FormatDuration(sec).c_str());
    return;
  }
  MUVLA_CHECK(!args.from.empty(), "release: --from DIR (a `muvla reproduce --out` directory), "
              "--check or --list is needed");
  const Preset p = LoadPreset(args.preset);
  int added = 0;
  for (const size_t i : TrainingOrder(p.conditions)) {
    const Condition& c = p.conditions[i];
    const std::string name = p.name + "/" + c.name;
    if (!core::FileExists(args.from + "/runs/" + c.name + "/latest")) {
      MUVLA_CHECK(!MatchingRelease(release, p, c).empty(),
                  "release {}: {}/runs/{} holds no run and the release has none that matches",
                  name, args.from, c.name);
      std::printf("release %s: already released (%s trained it from the release)\n", name.c_str(),
                  args.from.c_str());
      continue;
    }
    const nlohmann::json* have = release.Find(name);
    if (have != nullptr && have->at("files").at("model.safetensors").value("sha256", "") ==
                               core::Sha256File(train::ResolveCheckpoint(args.from + "/runs/" +
                                                                         c.name) +
                                                "/model.safetensors")) {
      std::printf("release %s: already released with these weights\n", name.c_str());
      continue;
    }
    release.Add(p, c, args.from, args.replace);
    const nlohmann::json& e = *release.Find(name);
    std::printf("release %s: %lld bytes -> %s\n", name.c_str(),
                (long long)e.value("bytes", int64_t(0)), release.RunDir(name).c_str());
    ++added;
  }
  std::printf("release %s: %d run%s added; manifest %s/manifest.json\n", args.models.c_str(), added,
              added == 1 ? "" : "s", args.models.c_str());
}

}  // namespace

void AddReleaseCommand(CLI::App& app) {
  auto args = std::make_shared<ReleaseArgs>();
  CLI::App* cmd = app.add_subcommand(
      "release", "released runs: add a reproduce directory's finished runs, check, or list them");
  cmd->add_option("--preset", args->preset.preset, "the preset that trained --from")
      ->capture_default_str();
  cmd->add_option("--from", args->from, "a `muvla reproduce --out` directory");
  cmd->add_option("--conditions", args->preset.conditions,
                  "Only these conditions and the chains they start from (comma list)");
  cmd->add_option("--models", args->models, "the release folder (manifest.json)")
      ->capture_default_str();
  cmd->add_flag("--replace", args->replace,
                "Replace released runs (only when the change alters a reported number)");
  cmd->add_flag("--check", args->check, "Check every released run against the manifest");
  cmd->add_flag("--no-query", args->no_query, "--check without loading the models");
  cmd->add_flag("--list", args->list, "One line per released run");
  cmd->callback([args] { RunRelease(*args); });
}

}  // namespace muvla::cli
