// The release manifest (<models>/manifest.json, docs/FORMATS.md "Released runs") read and
// checked against its schema in one place, so that every reader after it (muvla release --list
// and --check, reproduce's MatchingRelease, Release::Add) may index it without checking again.
// Needs neither libtorch nor MuJoCo (fuzz/release_manifest_fuzz.cc links it alone).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace muvla::cli {

constexpr const char* kManifestFormat = "muvla-release-manifest";
constexpr int kManifestVersion = 1;

// An empty manifest (no runs).
nlohmann::json EmptyReleaseManifest();

// Reads `path` and checks it (CheckReleaseManifest). Errors name the file.
nlohmann::json LoadReleaseManifest(const std::string& path);

// Checks a manifest read from `source`: its format and version, and for every run entry
// "<preset>/<condition>" the type of each field the readers use:
//   preset, condition     plain names (no '/', not '.' or '..') that make up the entry's key
//   files                 {plain file name: {"sha256": 64 hex digits, "bytes": integer >= 0}},
//                         model.safetensors among them
//   init                  null, or {"name": a run key, "model_sha256": 64 hex digits}
//   results               null, or {"file": plain name, "episodes_per_task": integer >= 0,
//                         "success": {task: number in [0, 1]}, "mean_success_rate": [0, 1], ...}
//   data                  {"tasks": [string], "collect": object}
//   training              {"steps": integer >= 0, other numbers}
//   auxiliary             {"run" and "chain": {"perception": [string], "answer": [string]}}
// and the optional command, train_command, commit (strings), commits ([string]), dirty
// (boolean) and bytes (integer >= 0). An error names the source, the run and the field.
void CheckReleaseManifest(const nlohmann::json& manifest, const std::string& source);

// Whether `name` can be one component of a path inside the release: not empty, no '/', no NUL,
// not "." or "..".
bool IsPlainName(const std::string& name);

// `muvla release --list`: one line per run (name, steps, per-task success or "not evaluated",
// the privileged signals of its chain). `runs` is a checked manifest's "runs".
std::string FormatReleaseList(const nlohmann::json& runs);

}  // namespace muvla::cli
