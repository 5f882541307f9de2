#include "cli/preset.h"

#include <algorithm>
#include <filesystem>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "cli/run_config.h"
#include "core/config.h"
#include "core/files.h"
#include "eval/splits.h"
#include "sim/task_util.h"

namespace muvla::cli {

namespace fs = std::filesystem;

std::vector<std::string> SplitCommaList(const std::vector<std::string>& args) {
  std::vector<std::string> out;
  for (const std::string& a : args) {
    size_t start = 0;
    while (start <= a.size()) {
      const size_t comma = a.find(',', start);
      const std::string part =
          a.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      if (!part.empty()) out.push_back(part);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
  }
  return out;
}

namespace {

std::string PresetPath(const std::string& preset) {
  if (core::FileExists(preset)) return preset;
  const std::string path = "configs/presets/" + preset + ".toml";
  if (core::FileExists(path)) return path;
  std::vector<std::string> names;  // the presets there are, when run from the repository root
  if (fs::is_directory("configs/presets")) {
    for (const std::string& f : core::ListFiles("configs/presets", ".toml"))
      names.push_back(fs::path(f).stem().string());
  }
  MUVLA_FAIL("preset '{}' not found: neither a file nor {} ({})", preset, path,
             names.empty() ? "run from the repository root"
                           : fmt::format("presets: {}", fmt::join(names, ", ")));
}

// The keys of [conditions.<name>], over those of the condition it extends (extends = "other",
// a listed condition or a [conditions.other] table used only as a template, itself perhaps
// extending another): its run file, chunk, init, eval and eval_tasks unless given here, and its
// set followed by this one's. `via` holds the names already on the way (a cycle is an error).
Condition ConditionKeys(const core::Config& cfg, const std::string& source, const std::string& name,
                        const fs::path& base, const std::string& config_dir,
                        std::vector<std::string> via) {
  const std::string key = "conditions." + name + ".";
  via.push_back(name);
  Condition c;
  c.config = config_dir + "/" + name + ".toml";
  if (cfg.Has(key + "extends")) {
    const std::string parent = cfg.GetString(key + "extends", "");
    MUVLA_CHECK(std::find(via.begin(), via.end(), parent) == via.end(),
                "{}: [conditions.{}] extends = '{}' comes back to itself ({} -> {})", source, name,
                parent, fmt::join(via, " -> "), parent);
    MUVLA_CHECK(cfg.Has("conditions." + parent),
                "{}: [conditions.{}] extends = '{}', which has no [conditions.{}] table", source,
                name, parent, parent);
    c = ConditionKeys(cfg, source, parent, base, config_dir, via);
  }
  c.name = name;
  if (cfg.Has(key + "config")) c.config = (base / cfg.GetString(key + "config", "")).string();
  for (const std::string& s : cfg.GetStrings(key + "set", {})) c.set.push_back(s);
  c.chunk = cfg.GetInteger<int>(key + "chunk", c.chunk);
  c.init = cfg.GetString(key + "init", c.init);
  c.evaluate = cfg.GetBool(key + "eval", c.evaluate);
  c.eval_tasks = cfg.GetStrings(key + "eval_tasks", c.eval_tasks);
  return c;
}

}  // namespace

Preset LoadPreset(const PresetRequest& args) {
  Preset p;
  p.source = PresetPath(args.preset);
  p.name = fs::path(p.source).stem().string();
  const core::Config cfg = core::Config::Load(p.source);
  const fs::path base = fs::path(p.source).parent_path();
  cfg.GetString("preset.description", "");
  p.task_params = sim::ParseTaskParams(cfg.GetStrings("preset.task_params", {}));

  p.collect_tasks = eval::ResolveTaskList(cfg.GetStrings("collect.tasks", {"train"}));
  const int episodes = cfg.GetInteger<int>("collect.episodes", 50);
  for (const std::string& t : p.collect_tasks) {
    p.collect_episodes[t] = cfg.GetInteger<int>("collect.episodes_per_task." + t, episodes);
    if (args.collect_episodes > 0) p.collect_episodes[t] = args.collect_episodes;
  }
  p.collect_seed = cfg.GetInteger<uint64_t>("collect.seed", 0);
  p.collect_min_length = cfg.GetInteger<int>("collect.min_length", 10);
  p.collect_noise = cfg.GetDouble("collect.noise", 0.0);
  p.collect_hold = cfg.GetInteger<int>("collect.hold", 0);
  MUVLA_CHECK(p.collect_hold >= 0, "preset {}: [collect] hold must be >= 0, got {}", p.source,
              p.collect_hold);

  const std::string config_dir = (base / cfg.GetString("train.config_dir", "..")).string();
  const std::vector<std::string> common_set = cfg.GetStrings("train.set", {});
  p.train_threads = cfg.GetInteger<int>("train.threads", 0);
  if (args.threads > 0) p.train_threads = args.threads;
  p.train_parallel = cfg.GetInteger<int>("train.parallel", 1);
  if (args.parallel > 0) p.train_parallel = args.parallel;
  MUVLA_CHECK(p.train_parallel >= 1, "{}: [train] parallel = {} (must be >= 1)", p.source,
              p.train_parallel);
  const std::vector<std::string> all = cfg.GetStrings("train.conditions", {});
  MUVLA_CHECK(!all.empty(), "{}: [train] conditions lists no condition", p.source);
  std::vector<Condition> conditions;
  for (const std::string& name : all) {
    Condition c = ConditionKeys(cfg, p.source, name, base, config_dir, {});
    std::vector<std::string> set = common_set;
    set.insert(set.end(), c.set.begin(), c.set.end());
    set.insert(set.end(), args.set.begin(), args.set.end());
    c.set = set;
    conditions.push_back(c);
  }
  const std::string names = fmt::format("{}", fmt::join(all, ", "));
  // every init names another condition, and following them never comes back (no cycle)
  for (const Condition& c : conditions) {
    std::string at = c.name;
    for (size_t hops = 0; !FindByName(conditions, at)->init.empty(); ++hops) {
      const std::string& next = FindByName(conditions, at)->init;
      MUVLA_CHECK(FindByName(conditions, next) != nullptr,
                  "{}: [conditions.{}] init = '{}' is not a condition of the preset; it has: {}",
                  p.source, at, next, names);
      MUVLA_CHECK(next != c.name && hops < conditions.size(),
                  "{}: the init chain of condition '{}' comes back to '{}' (a cycle)", p.source,
                  c.name, next);
      at = next;
    }
  }
  std::vector<std::string> chosen = SplitCommaList(args.conditions);
  for (const std::string& name : chosen) {
    MUVLA_CHECK(FindByName(conditions, name) != nullptr,
                "--conditions: '{}' is not a condition of {}; it has: {}", name, p.source, names);
  }
  // a chosen condition brings the chain it starts from (trained first, or skipped if done)
  for (size_t i = 0; i < chosen.size(); ++i) {
    const std::string& init = FindByName(conditions, chosen[i])->init;
    if (!init.empty() && std::find(chosen.begin(), chosen.end(), init) == chosen.end())
      chosen.push_back(init);
  }
  for (const Condition& c : conditions) {  // declaration order (the table's columns)
    if (chosen.empty() || std::find(chosen.begin(), chosen.end(), c.name) != chosen.end())
      p.conditions.push_back(c);
  }
  for (const Condition& c : p.conditions) {
    MUVLA_CHECK(core::FileExists(c.config), "{}: condition '{}': run file {} does not exist",
                p.source, c.name, c.config);
  }

  // read every preset key (unused keys are errors), then apply the command-line overrides
  const std::vector<std::string> eval_tasks = cfg.GetStrings("eval.tasks", {"train"});
  p.eval_tasks = eval::ResolveTaskList(args.eval_tasks.empty() ? eval_tasks : args.eval_tasks);
  for (Condition& c : p.conditions) {  // --eval-tasks wins over a condition's own list too
    c.eval_tasks = c.eval_tasks.empty() || !args.eval_tasks.empty()
                       ? p.eval_tasks
                       : eval::ResolveTaskList(c.eval_tasks);
  }
  p.eval_episodes = cfg.GetInteger<int>("eval.episodes", 100);
  if (args.episodes > 0) p.eval_episodes = args.episodes;
  p.eval_num_envs = cfg.GetInteger<int>("eval.num_envs", 8);
  p.eval_env_threads = cfg.GetInteger<int>("eval.env_threads", 0);
  p.eval_threads = cfg.GetInteger<int>("eval.threads", 0);
  const std::string paper = cfg.GetString("table.paper", "");
  if (!paper.empty()) {
    p.table_paper = (base / paper).lexically_normal().string();
    MUVLA_CHECK(core::FileExists(p.table_paper), "{}: [table] paper = '{}': {} does not exist",
                p.source, paper, p.table_paper);
  }
  cfg.CheckAllKeysUsed();

  // collect only what the chosen conditions train on (all of [collect] tasks without
  // --conditions), in the preset's order
  std::vector<std::string> needed;
  for (const Condition& c : p.conditions)
    for (const std::string& t : TrainTasks(p, c)) needed.push_back(t);
  std::vector<std::string> collect;
  for (const std::string& t : p.collect_tasks)
    if (std::find(needed.begin(), needed.end(), t) != needed.end()) collect.push_back(t);
  p.collect_tasks = collect;
  return p;
}

std::vector<std::string> EvalTasks(const Preset& p) {
  std::vector<std::string> tasks;
  for (const Condition& c : p.conditions)
    for (const std::string& t : c.evaluate ? c.eval_tasks : std::vector<std::string>())
      if (std::find(tasks.begin(), tasks.end(), t) == tasks.end()) tasks.push_back(t);
  return tasks;
}

// TOML array of strings: ["a", "b"] (JSON string escapes are valid TOML basic strings).
namespace {

std::string TomlStrings(const std::vector<std::string>& items) {
  std::string s = "[";
  for (size_t i = 0; i < items.size(); ++i) s += (i ? ", " : "") + nlohmann::json(items[i]).dump();
  return s + "]";
}

}  // namespace

std::vector<std::string> TrainTasks(const Preset& p, const Condition& c) {
  const RunConfig rc = LoadRunConfig(c.config, c.set);
  if (rc.train.data.empty()) return p.collect_tasks;
  std::vector<std::string> tasks;
  for (const std::string& d : rc.train.data) {
    std::string task = fs::path(d).filename().string();
    if (task.empty()) task = fs::path(d).parent_path().filename().string();
    MUVLA_CHECK(std::find(p.collect_tasks.begin(), p.collect_tasks.end(), task) !=
                    p.collect_tasks.end(),
                "condition '{}' ({}) trains on '{}' (task '{}'), which "
                "preset {} does not collect; add it to [collect] tasks",
                c.name, c.config, d, task, p.source);
    tasks.push_back(task);
  }
  return tasks;
}

std::vector<std::string> TrainOverrides(const Preset& p, const Condition& c,
                                        const std::string& data_dir) {
  std::vector<std::string> dirs;
  for (const std::string& t : TrainTasks(p, c)) dirs.push_back(data_dir + "/" + t);
  std::vector<std::string> set = c.set;
  set.push_back("train.data=" + TomlStrings(dirs));
  return set;
}

nlohmann::json CollectRequest(const Preset& p, const std::string& task) {
  nlohmann::json want = {{"task", task},
                         {"episodes", p.collect_episodes.at(task)},
                         {"seed", p.collect_seed},
                         {"min_length", p.collect_min_length},
                         {"task_params", p.task_params}};
  if (p.collect_noise > 0) want["noise"] = p.collect_noise;  // old markers stay valid
  if (p.collect_hold > 0) want["hold"] = p.collect_hold;
  return want;
}

}  // namespace muvla::cli
