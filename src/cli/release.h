// Released runs: trained runs and their results, tracked in git (models/ in the repository), so
// that an experiment outlives the machine it ran on and a user evaluates or fine-tunes without
// training first. docs/FORMATS.md, "Released runs", describes the layout and the manifest:
//   <models>/manifest.json          one entry per run, keyed "<preset>/<condition>"
//   <models>/<preset>/<condition>/  model.safetensors (fp32) config.json stats.json
//                                   tokenizer.json trainer.json run_config.json cost.json
//                                   provenance.json [results.json]; no optimizer state
// A released run directory is a checkpoint directory: `muvla eval --checkpoint` and
// `muvla train --init` take it as they take any other.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/preset.h"
#include "cli/release_manifest.h"

namespace muvla::cli {

constexpr int64_t kMaxRunBytes = int64_t(8) << 20;        // one released run, all its files
constexpr int64_t kMaxReleaseBytes = int64_t(120) << 20;  // the folder (git history counts too)

class Release {
 public:
  // The release in `dir`: its manifest.json, checked (LoadReleaseManifest), or an empty release
  // when there is none. Errors name the file and what is wrong with it.
  static Release Load(const std::string& dir);

  const std::string& dir() const { return dir_; }
  const nlohmann::json& runs() const { return manifest_.at("runs"); }
  // The entry of run `name` ("<preset>/<condition>"); nullptr when it is not released.
  const nlohmann::json* Find(const std::string& name) const;
  std::string RunDir(const std::string& name) const { return dir_ + "/" + name; }

  // Copies the finished run `run_dir` of condition `c` (trained by reproduce into `out`, the
  // preset's output directory) into <dir>/<preset>/<condition>/ with its results (when `c` is
  // evaluated, <out>/results/<c>.json must be complete and of this run's weights) and adds its
  // entry. Its init must be released already, with the weights it started from. Refuses to
  // replace a released run unless `replace`. Writes the manifest atomically.
  void Add(const Preset& p, const Condition& c, const std::string& out, bool replace);

 private:
  void Save() const;
  std::string dir_;
  nlohmann::json manifest_;
};

// Steps of the run's latest checkpoint, or of the checkpoint `run_dir` itself (a released run);
// -1: none.
int64_t TrainedSteps(const std::string& run_dir);

// The released run of `c` when it trained what the preset asks for now: the same model config,
// the same train config (apart from the output, data and init paths and the thread count), the
// same demonstrations (tasks and collect request) and, down its init chain, the released run it
// started from with the weights it started from. "" when there is none; `why_not` (if given)
// then says what differs when an entry exists.
std::string MatchingRelease(const Release& release, const Preset& p, const Condition& c,
                            std::string* why_not = nullptr);

// What `muvla release --check` found: one line per problem (file and what is wrong).
struct ReleaseCheck {
  int runs = 0;
  int queried = 0;  // models loaded and asked for one action
  std::vector<std::string> problems;
};

// Checks every entry: the files exist with the manifest's sha256 (and no others), each run's
// size and the folder's are within budget, results.json agrees with the manifest (weights,
// per-task success, episodes), the init names a released run with the recorded weights; and,
// with `query`, every model loads and answers one observation of its first task with a finite
// action. Seconds, not minutes.
ReleaseCheck CheckRelease(const Release& release, bool query);

}  // namespace muvla::cli
