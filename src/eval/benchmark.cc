#include "eval/benchmark.h"

#include <mujoco/mujoco.h>

#include "core/error.h"
#include "core/files.h"
#include "core/progress.h"
#include "eval/rollout.h"

namespace muvla::eval {

namespace {

nlohmann::json ParamsJson(const sim::TaskParams& params) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [k, v] : params) j[k] = v;
  return j;
}

void Summarise(nlohmann::json* doc) {
  double sum = 0;
  int tasks = 0;
  for (auto& [name, t] : (*doc)["tasks"].items()) {
    const auto& eps = t["episodes"];
    int success = 0;
    double length = 0;
    for (const auto& e : eps) {
      success += e["success_once"].get<bool>() ? 1 : 0;
      length += e["length"].get<int>();
    }
    const int n = int(eps.size());
    t["episodes_done"] = n;
    t["success_rate"] = n ? double(success) / n : 0.0;
    t["mean_length"] = n ? length / n : 0.0;
    sum += t["success_rate"].get<double>();
    ++tasks;
  }
  (*doc)["mean_success_rate"] = tasks ? sum / tasks : 0.0;
}

}  // namespace

std::vector<uint64_t> BenchmarkSeeds(int episodes) {
  MUVLA_CHECK(episodes >= 0, "BenchmarkSeeds: episodes {} < 0", episodes);
  std::vector<uint64_t> seeds(episodes);
  for (int i = 0; i < episodes; ++i) seeds[i] = kEvalSeedBase + uint64_t(i);
  return seeds;
}

nlohmann::json RunBenchmark(const BenchmarkConfig& config, Policy* policy) {
  MUVLA_CHECK(policy != nullptr, "RunBenchmark: no policy");
  MUVLA_CHECK(!config.tasks.empty(), "RunBenchmark: no tasks");
  MUVLA_CHECK(config.episodes >= 1, "RunBenchmark: episodes {} < 1", config.episodes);
  nlohmann::json doc;
  const nlohmann::json params = ParamsJson(config.params);
  if (!config.out_path.empty() && core::FileExists(config.out_path)) {
    doc = nlohmann::json::parse(core::ReadFile(config.out_path));
    const auto expect = [&](const char* key, const nlohmann::json& value) {
      MUVLA_CHECK(doc.value(key, nlohmann::json()) == value,
                  "{}: cannot resume: '{}' is {} in the file but {} now; delete the file or "
                  "choose another --out", config.out_path, key, doc.value(key, nlohmann::json()).dump(),
                  value.dump());
    };
    expect("format", "muvla-eval");
    expect("policy", policy->name());
    expect("episodes_per_task", config.episodes);
    expect("params", params);
  } else {
    doc["format"] = "muvla-eval";
    doc["format_version"] = 1;
    doc["policy"] = policy->name();
    doc["simulator"] = std::string("MuJoCo ") + mj_versionString();
    doc["seed_base"] = kEvalSeedBase;
    doc["episodes_per_task"] = config.episodes;
    doc["params"] = params;
    doc["tasks"] = nlohmann::json::object();
  }
  const std::vector<uint64_t> all_seeds = BenchmarkSeeds(config.episodes);
  int64_t total = int64_t(config.tasks.size()) * config.episodes, done = 0;
  core::Progress progress("eval " + policy->name(), total);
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
    RolloutConfig rc{task, config.params, config.num_envs};
    int successes = 0, finished = 0;
    RunEpisodes(rc, policy, seeds, {}, [&](const EpisodeRecord& r) {
      nlohmann::json e;
      e["i"] = index[r.index];
      e["seed"] = r.seed;
      e["success_once"] = r.success_once;
      e["length"] = r.length;
      e["first_success"] = r.first_success;
      e["return"] = r.episode_return;
      e["info"] = ParamsJson(r.info);
      t["episodes"].push_back(e);
      successes += r.success_once ? 1 : 0;
      ++finished;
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
  }
  Summarise(&doc);
  if (!config.out_path.empty()) core::WriteFileAtomic(config.out_path, doc.dump(2) + "\n");
  if (config.progress) progress.Finish();
  return doc;
}

}  // namespace muvla::eval
