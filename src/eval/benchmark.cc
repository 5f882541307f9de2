#include "eval/benchmark.h"

#include <chrono>
#include <filesystem>
#include <map>
#include <utility>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <mujoco/mujoco.h>

#include "core/error.h"
#include "core/files.h"
#include "core/progress.h"
#include "eval/rollout.h"

namespace muvla::eval {

nlohmann::json TaskParamsJson(const sim::TaskParams& params) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [k, v] : params) j[k] = v;
  return j;
}

namespace {

void Summarise(nlohmann::json* doc) {
  double sum = 0;
  int tasks = 0;
  for (auto& [name, t] : (*doc)["tasks"].items()) {
    const auto& eps = t["episodes"];
    int success = 0;
    double length = 0;
    std::map<std::string, std::pair<double, int>> outcome;  // key -> (sum, episodes with it)
    for (const auto& e : eps) {
      success += e["success_once"].get<bool>() ? 1 : 0;
      length += e["length"].get<int>();
      if (!e.contains("outcome")) continue;
      for (const auto& [key, value] : e["outcome"].items()) {
        outcome[key].first += value.get<double>();
        ++outcome[key].second;
      }
    }
    const int n = int(eps.size());
    t["episodes_done"] = n;
    t["success_rate"] = n ? double(success) / n : 0.0;
    t["mean_length"] = n ? length / n : 0.0;
    if (!outcome.empty()) {
      nlohmann::json means = nlohmann::json::object();
      for (const auto& [key, sum_count] : outcome) means[key] = sum_count.first / sum_count.second;
      t["outcome_means"] = means;
    }
    sum += t["success_rate"].get<double>();
    ++tasks;
  }
  (*doc)["mean_success_rate"] = tasks ? sum / tasks : 0.0;
}

}  // namespace

bool BenchmarkComplete(const std::string& path, const std::vector<std::string>& tasks,
                       int episodes) {
  if (!core::FileExists(path)) return false;
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(core::ReadFile(path));
  } catch (const nlohmann::json::exception&) {
    return false;
  }
  if (doc.value("episodes_per_task", -1) != episodes || !doc.contains("tasks")) return false;
  for (const std::string& task : tasks) {
    const std::string id = sim::FindTask(task).name;
    if (!doc["tasks"].contains(id) || doc["tasks"][id].value("episodes_done", 0) < episodes)
      return false;
  }
  return true;
}

std::vector<uint64_t> BenchmarkSeeds(int episodes, uint64_t base) {
  MUVLA_CHECK(episodes >= 0, "BenchmarkSeeds: episodes {} < 0", episodes);
  std::vector<uint64_t> seeds(episodes);
  for (int i = 0; i < episodes; ++i) seeds[i] = base + uint64_t(i);
  return seeds;
}

nlohmann::json RunBenchmark(const BenchmarkConfig& config, Policy* policy) {
  MUVLA_CHECK(policy != nullptr, "RunBenchmark: no policy");
  MUVLA_CHECK(!config.tasks.empty(), "RunBenchmark: no tasks");
  MUVLA_CHECK(config.episodes >= 1, "RunBenchmark: episodes {} < 1", config.episodes);
  MUVLA_CHECK(config.seed_base == kEvalSeedBase || config.seed_base == kValidationSeedBase,
              "RunBenchmark: seed_base {} is neither the protocol's ({}) nor the validation "
              "range's ({})", config.seed_base, kEvalSeedBase, kValidationSeedBase);
  MUVLA_CHECK(uint64_t(config.episodes) <= kReservedSeedSpan,
              "RunBenchmark: {} episodes exceed the {} seeds of a reserved range",
              config.episodes, kReservedSeedSpan);
  nlohmann::json doc;
  const nlohmann::json params = TaskParamsJson(config.params);
  MUVLA_CHECK(config.eval_mode == "receding" || config.eval_mode == "chunk",
              "RunBenchmark: eval_mode must be 'receding' or 'chunk', got '{}'", config.eval_mode);
  const std::string sha = config.checkpoint.is_object()
                              ? config.checkpoint.value("weights_sha256", std::string())
                              : std::string();
  for (const std::string* path : {&config.out_path, &config.trace_path})
    MUVLA_CHECK(path->empty() || !std::filesystem::is_directory(*path),
                "'{}' is a directory: the {} must be a file path, e.g. '{}/{}'", *path,
                path == &config.out_path ? "results (--out)" : "trace (--trace)", *path,
                path == &config.out_path ? "results.json" : "trace.csv");
  if (!config.out_path.empty() && core::FileExists(config.out_path)) {
    try {
      doc = nlohmann::json::parse(core::ReadFile(config.out_path));
    } catch (const nlohmann::json::exception& e) {
      MUVLA_FAIL("{}: cannot resume: not valid JSON ({}); delete the file or choose another --out",
                 config.out_path, e.what());
    }
    const auto expect = [&](const char* key, const nlohmann::json& value) {
      MUVLA_CHECK(doc.value(key, nlohmann::json()) == value,
                  "{}: cannot resume: '{}' is {} in the file but {} now; delete the file or "
                  "choose another --out", config.out_path, key, doc.value(key, nlohmann::json()).dump(),
                  value.dump());
    };
    // the episodes recorded, as the resume reads them (a damaged file is an error naming it,
    // not a bare JSON type error)
    try {
      MUVLA_CHECK(doc.is_object(), "{}: cannot resume: not a results object", config.out_path);
      // a named copy: items() of the temporary value() would outlive it (ASan)
      const nlohmann::json tasks = doc.value("tasks", nlohmann::json::object());
      MUVLA_CHECK(tasks.is_object(), "{}: cannot resume: 'tasks' is not an object", config.out_path);
      for (const auto& [task, t] : tasks.items()) {
        if (!t.contains("episodes")) continue;
        for (const auto& e : t.at("episodes")) {
          (void)e.at("i").get<int>();
          (void)e.at("length").get<int>();
          (void)e.at("success_once").get<bool>();
        }
      }
      const nlohmann::json ck = doc.value("checkpoint", nlohmann::json());
      if (ck.is_object()) (void)ck.value("weights_sha256", std::string());
      (void)doc.value("episodes_per_task", 0);
    } catch (const nlohmann::json::exception& e) {
      MUVLA_FAIL("{}: cannot resume: a recorded field has the wrong type or is missing ({}); delete "
                 "the file or choose another --out", config.out_path, e.what());
    }
    expect("format", "muvla-eval");
    expect("seed_base", config.seed_base);
    const nlohmann::json file_ck = doc.value("checkpoint", nlohmann::json());
    const std::string file_sha = file_ck.is_object()
                                     ? file_ck.value("weights_sha256", std::string())
                                     : std::string();
    MUVLA_CHECK(file_sha == sha,
                "{}: cannot resume: the file was written by checkpoint {} (weights SHA-256 {}) but "
                "this run evaluates {} (weights SHA-256 {}); delete the file or choose another --out",
                config.out_path, file_ck.is_object() ? file_ck.value("dir", "?") : "none",
                file_sha.empty() ? "none" : file_sha,
                config.checkpoint.is_object() ? config.checkpoint.value("dir", "?") : "none",
                sha.empty() ? "none" : sha);
    expect("eval_mode", config.eval_mode);
    expect("chunk", config.chunk);
    expect("policy", policy->name());
    if (config.allow_more_episodes && doc.value("episodes_per_task", 0) < config.episodes)
      doc["episodes_per_task"] = config.episodes;
    expect("episodes_per_task", config.episodes);
    expect("params", params);
  } else {
    doc["format"] = "muvla-eval";
    doc["format_version"] = 2;
    doc["policy"] = policy->name();
    if (!config.condition.empty()) doc["condition"] = config.condition;
    doc["eval_mode"] = config.eval_mode;
    doc["chunk"] = config.chunk;
    doc["checkpoint"] = config.checkpoint;
    doc["config"] = config.config;
    doc["run_config"] = config.run_config;
    doc["simulator"] = std::string("MuJoCo ") + mj_versionString();
    doc["seed_base"] = config.seed_base;
    doc["episodes_per_task"] = config.episodes;
    doc["params"] = params;
    doc["tasks"] = nlohmann::json::object();
  }
  // informational (the run may have been trained further): the latest record wins
  if (!config.training_cost.is_null()) doc["training_cost"] = config.training_cost;
  const std::vector<uint64_t> all_seeds = BenchmarkSeeds(config.episodes, config.seed_base);
  int64_t total = int64_t(config.tasks.size()) * config.episodes, done = 0;
  core::Progress progress("eval " + policy->name(), total);
  std::string trace =
      "task,i,seed,t,phase,tcp_x,tcp_y,tcp_z,roll,pitch,yaw,gripper,a0,a1,a2,a3,a4,a5,a6,"
      "reward,success\n";
  for (const std::string& task_arg : config.tasks) {
    const std::string task = sim::FindTask(task_arg).name;  // canonical id
    nlohmann::json& t = doc["tasks"][task];
    if (!t.contains("episodes")) t["episodes"] = nlohmann::json::array();
    std::vector<bool> have(config.episodes, false);
    for (const auto& e : t["episodes"]) {
      const int i = e["i"].get<int>();
      if (i >= 0 && i < config.episodes) have[i] = true;
    }
    std::vector<uint64_t> seeds;
    std::vector<int> index;
    for (int i = 0; i < config.episodes; ++i) {
      if (!have[i]) {
        seeds.push_back(all_seeds[i]);
        index.push_back(i);
      } else {
        ++done;
      }
    }
    RolloutConfig rc{task, config.params, config.num_envs, config.env_threads, config.pipeline};
    int successes = 0, finished = 0;
    // wall time spent on this task, summed over the runs that wrote its episodes
    const double seconds_before = t.value("seconds", 0.0);
    const auto task_start = std::chrono::steady_clock::now();
    StepObserver on_step;
    if (!config.trace_path.empty()) {
      on_step = [&](int, int episode, const core::Observation& obs, const core::Action& a,
                    const sim::StepResult& r) {
        trace += fmt::format("{},{},{},{},{},{:.6f},{:.6f},{},{:d}\n", task, index[episode],
                             seeds[episode], obs.step, obs.phase, fmt::join(obs.proprio, ","),
                             fmt::join(a, ","), r.reward, int(r.success));
      };
    }
    RunEpisodes(rc, policy, seeds, on_step, [&](const EpisodeRecord& r) {
      nlohmann::json e;
      e["i"] = index[r.index];
      e["seed"] = r.seed;
      e["success_once"] = r.success_once;
      e["length"] = r.length;
      e["first_success"] = r.first_success;
      e["return"] = r.episode_return;
      e["info"] = TaskParamsJson(r.info);
      if (!r.outcome.empty()) e["outcome"] = TaskParamsJson(r.outcome);
      t["episodes"].push_back(e);
      successes += r.success_once ? 1 : 0;
      ++finished;
      t["seconds"] = seconds_before + std::chrono::duration<double>(
                                          std::chrono::steady_clock::now() - task_start).count();
      Summarise(&doc);
      if (!config.out_path.empty()) core::WriteFileAtomic(config.out_path, doc.dump(2) + "\n");
      if (config.progress) {
        progress.Update(++done, fmt::format("{} SR {:.2f}", task,
                                            t["success_rate"].get<double>()));
      }
    });
    // keep episodes ordered by index in the file
    std::sort(t["episodes"].begin(), t["episodes"].end(),
              [](const nlohmann::json& a, const nlohmann::json& b) { return a["i"] < b["i"]; });
    if (!config.trace_path.empty()) core::WriteFileAtomic(config.trace_path, trace);
  }
  Summarise(&doc);
  if (!config.out_path.empty()) core::WriteFileAtomic(config.out_path, doc.dump(2) + "\n");
  if (config.progress) progress.Finish();
  return doc;
}

}  // namespace muvla::eval
