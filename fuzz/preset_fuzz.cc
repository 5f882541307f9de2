// libFuzzer target for preset files (`muvla reproduce --preset`, configs/presets/*.toml):
// cli::LoadPreset (every key, the conditions and their init chains, task lists and splits, task
// parameters, the run files each condition names), then what reproduce and release derive from
// a loaded preset: the training order, each condition's training tasks and overrides, the
// collect requests, the evaluation tasks. Contract: any bytes either load or throw core::Error;
// a loaded preset derives all of that without an error, its chosen conditions bring their
// whole init chains, and the training order places every condition after its init.
//
// The input is written to <scratch>/configs/presets/input.toml, beside a copy of the
// repository's run files (configs/*.toml), so the committed presets load as they are. A first
// line "#conditions a,b" is the --conditions argument.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "cli/preset.h"
#include "core/error.h"
#include "eval/splits.h"
#include "sim/task.h"

// The task names through the registry: those of the table's splits and the synthetic tasks,
// without MuJoCo (LoadPreset only checks names).
namespace muvla::sim {
const std::vector<TaskEntry>& Registry() {
  static const std::vector<TaskEntry> entries = [] {
    std::vector<TaskEntry> e;
    for (const eval::TableSplit& s : eval::TableSplits())
      for (const std::string& t : s.tasks) e.push_back({t, "", nullptr});
    for (const char* t : {"DelayedCue3-v0", "DelayedCue5-v0", "DelayedCueShuffled3-v0"})
      e.push_back({t, "DelayedCue", nullptr});
    return e;
  }();
  return entries;
}
const TaskEntry& FindTask(const std::string& name) {
  std::string lower = name;
  for (char& c : lower) c = char(std::tolower((unsigned char)c));
  for (const TaskEntry& e : Registry()) {
    std::string n = e.name;
    for (char& c : n) c = char(std::tolower((unsigned char)c));
    if (n == lower) return e;
  }
  MUVLA_FAIL("unknown task '{}' (fuzz registry)", name);
}
}  // namespace muvla::sim

namespace {

namespace fs = std::filesystem;

// <scratch>/configs with the repository's run files; removed at exit.
const std::string& ScratchConfigs() {
  static const std::string dir = [] {
    const fs::path root = fs::temp_directory_path() / ("muvla-fuzz-preset-" + std::to_string(getpid()));
    fs::create_directories(root / "configs" / "presets");
    for (const auto& f : fs::directory_iterator(fs::path(MUVLA_SOURCE_DIR) / "configs"))
      if (f.path().extension() == ".toml") fs::copy_file(f.path(), root / "configs" / f.path().filename());
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(fs::temp_directory_path() / ("muvla-fuzz-preset-" + std::to_string(getpid())), ec);
    });
    return (root / "configs").string();
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace muvla;
  const std::string text(reinterpret_cast<const char*>(data), size);
  cli::PresetRequest request;
  request.preset = ScratchConfigs() + "/presets/input.toml";
  if (text.rfind("#conditions ", 0) == 0) {
    const size_t eol = text.find('\n');
    request.conditions.push_back(text.substr(12, eol == std::string::npos ? std::string::npos : eol - 12));
  }
  {  // a plain write: no fsync per input
    std::ofstream out(request.preset, std::ios::binary | std::ios::trunc);
    out.write(text.data(), std::streamsize(text.size()));
    if (!out) std::abort();
  }
  cli::Preset p;
  try {
    p = cli::LoadPreset(request);
  } catch (const core::Error&) {
    return 0;
  }
  // a loaded preset: everything reproduce derives from it works
  if (p.conditions.empty()) std::abort();
  const std::vector<size_t> order = cli::TrainingOrder(p.conditions);
  std::vector<bool> placed(p.conditions.size(), false);
  for (size_t i : order) {
    const cli::Condition& c = p.conditions[i];
    if (!c.init.empty()) {  // its init is chosen too, and trains first
      const cli::Condition* init = cli::FindByName(p.conditions, c.init);
      if (init == nullptr || !placed[size_t(init - p.conditions.data())]) std::abort();
    }
    placed[i] = true;
    (void)cli::TrainOverrides(p, c, "data");
    (void)cli::TrainsAlone(p.conditions, i);
  }
  for (const std::string& t : p.collect_tasks) (void)cli::CollectRequest(p, t).dump();
  (void)cli::EvalTasks(p);
  return 0;
}
