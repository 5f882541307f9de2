#include "cli/release.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include <fmt/format.h>

#include "cli/run_config.h"
#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "eval/benchmark.h"
#include "eval/vla_policy.h"
#include "sim/task.h"
#include "train/checkpoint.h"
#include "train/loss_terms.h"

namespace muvla::cli {

namespace fs = std::filesystem;

namespace {

// A train config as JSON with what does not change what is trained left out: the output and
// init paths and the thread count; the data directories reduced to their task names.
nlohmann::json TrainIdentity(nlohmann::json train) {
  // where a run starts from and its threads are not what it trains; init_fresh only says how
  // the init loads (runs released before it existed loaded the same way without it)
  for (const char* key : {"out", "init", "init_fresh", "threads"}) train.erase(key);
  if (train.contains("data") && train["data"].is_array()) {
    for (nlohmann::json& d : train["data"]) {
      fs::path path(d.get<std::string>());
      d = path.filename().empty() ? path.parent_path().filename().string()
                                  : path.filename().string();
    }
  }
  return train;
}

// {"model": ..., "train": TrainIdentity(...)} of a run's config.json. A field the run's config
// lacks (its muvla predates the option) counts at the option's default: options are added with
// the default that keeps the earlier behaviour, so the run trained as with that default.
nlohmann::json RunIdentity(const nlohmann::json& config) {
  nlohmann::json model = nlohmann::json::parse(model::ModelConfig().ToJson());
  nlohmann::json train = nlohmann::json::parse(train::TrainConfig().ToJson());
  model.update(config.at("model"));  // the run's own values over the defaults
  train.update(config.at("train"));
  return {{"model", model}, {"train", TrainIdentity(train)}};
}

// {"model": ..., "train": TrainIdentity(...)} of what the preset trains for `c` now.
nlohmann::json ExpectedConfig(const Preset& p, const Condition& c) {
  const RunConfig rc = LoadRunConfig(c.config, TrainOverrides(p, c, "data"));
  return {{"model", nlohmann::json::parse(rc.model.ToJson())},
          {"train", TrainIdentity(nlohmann::json::parse(rc.train.ToJson()))}};
}

// The collect requests of the tasks `c` trains on, by task.
nlohmann::json CollectRequests(const Preset& p, const Condition& c) {
  nlohmann::json data = nlohmann::json::object();
  for (const std::string& t : TrainTasks(p, c)) data[t] = CollectRequest(p, t);
  return data;
}

// `a` with the entries of `b` it lacks, per kind.
nlohmann::json UnionSignals(nlohmann::json a, const nlohmann::json& b) {
  for (const char* kind : {"perception", "answer"})
    for (const nlohmann::json& k : b.value(kind, nlohmann::json::array()))
      if (std::find(a[kind].begin(), a[kind].end(), k) == a[kind].end()) a[kind].push_back(k);
  return a;
}

std::string ModelSha(const nlohmann::json& entry) {
  return entry.at("files").at("model.safetensors").at("sha256").get<std::string>();
}

// The first difference between two JSON objects, as "key: a (want_label) vs b (have_label)"
// ("" when equal).
std::string FirstDifference(const nlohmann::json& want, const nlohmann::json& have,
                            const std::string& prefix = "", const char* want_label = "preset",
                            const char* have_label = "release") {
  if (want == have) return "";
  if (want.is_object() && have.is_object()) {
    std::set<std::string> keys;
    for (auto it = want.begin(); it != want.end(); ++it) keys.insert(it.key());
    for (auto it = have.begin(); it != have.end(); ++it) keys.insert(it.key());
    for (const std::string& k : keys) {
      const nlohmann::json a = want.contains(k) ? want[k] : nlohmann::json();
      const nlohmann::json b = have.contains(k) ? have[k] : nlohmann::json();
      const std::string d = FirstDifference(a, b, prefix.empty() ? k : prefix + "." + k,
                                            want_label, have_label);
      if (!d.empty()) return d;
    }
  }
  return fmt::format("{}: {} ({}) vs {} ({})", prefix, want.dump(), want_label, have.dump(),
                     have_label);
}

}  // namespace

Release Release::Load(const std::string& dir) {
  Release r;
  r.dir_ = dir;
  const std::string path = dir + "/manifest.json";
  if (!core::FileExists(path)) {
    r.manifest_ = EmptyReleaseManifest();
    return r;
  }
  r.manifest_ = LoadReleaseManifest(path);
  return r;
}

const nlohmann::json* Release::Find(const std::string& name) const {
  const nlohmann::json& r = runs();
  auto it = r.find(name);
  return it == r.end() ? nullptr : &*it;
}

void Release::Save() const {
  core::MakeDirs(dir_);
  core::WriteFileAtomic(dir_ + "/manifest.json", manifest_.dump(2) + "\n");
}

void Release::Add(const Preset& p, const Condition& c, const std::string& out, bool replace) {
  const std::string name = p.name + "/" + c.name;
  const std::string run_dir = out + "/runs/" + c.name;
  const RunConfig rc = LoadRunConfig(c.config, TrainOverrides(p, c, out + "/data"));
  const int64_t steps = TrainedSteps(run_dir);
  MUVLA_CHECK(steps >= rc.train.steps, "release {}: {} is not finished (checkpoint at step {} of {})",
              name, run_dir, steps, rc.train.steps);
  MUVLA_CHECK(replace || Find(name) == nullptr,
              "release {}: already released in {} (--replace to replace it: only when the change "
              "alters a number docs/RESULTS.md reports)", name, RunDir(name));
  const std::string ck = train::ResolveCheckpoint(run_dir);
  const std::string model_sha = core::Sha256File(ck + "/model.safetensors");
  const nlohmann::json config = core::ReadJsonFile(ck + "/config.json");
  const std::string diff =
      FirstDifference(ExpectedConfig(p, c), RunIdentity(config), "", "preset", "run");
  MUVLA_CHECK(diff.empty(), "release {}: {} was trained with another config than the preset's: {}",
              name, run_dir, diff);

  nlohmann::json init = nullptr;
  if (!c.init.empty()) {
    const std::string init_name = p.name + "/" + c.init;
    const nlohmann::json* ie = Find(init_name);
    MUVLA_CHECK(ie != nullptr, "release {}: its init {} is not released (release it first)", name,
                init_name);
    const std::string from = config.at("train").value("init", "");
    MUVLA_CHECK(!from.empty(), "release {}: {} records no init", name, ck);
    const std::string from_sha =
        core::Sha256File(train::ResolveCheckpoint(from) + "/model.safetensors");
    MUVLA_CHECK(from_sha == ModelSha(*ie),
                "release {}: it started from {} (weights {}), not from the released {} ({})", name,
                from, from_sha.substr(0, 12), init_name, ModelSha(*ie).substr(0, 12));
    init = {{"name", init_name}, {"model_sha256", from_sha}};
  }
  // the run's own privileged signals, and those of its whole chain (its inits' included)
  const nlohmann::json own = train::AuxiliarySignals(config.at("train"));
  nlohmann::json chain = own;
  if (!init.is_null())
    chain = UnionSignals(chain, Find(init.at("name"))->at("auxiliary").at("chain"));

  nlohmann::json collect = nlohmann::json::object();
  for (const std::string& t : TrainTasks(p, c)) {
    const std::string marker = out + "/stages/collect-" + t + ".json";
    MUVLA_CHECK(core::FileExists(marker), "release {}: {} is missing (how {} was collected)", name,
                marker, t);
    collect[t] = core::ReadJsonFile(marker).at("request");
    MUVLA_CHECK(collect[t] == CollectRequest(p, t),
                "release {}: {} was collected as {}, the preset asks for {}", name, t,
                collect[t].dump(), CollectRequest(p, t).dump());
  }

  nlohmann::json results = nullptr, results_doc;
  const std::string results_path = out + "/results/" + c.name + ".json";
  if (c.evaluate) {
    MUVLA_CHECK(eval::BenchmarkComplete(results_path, c.eval_tasks, p.eval_episodes),
                "release {}: {} is missing or incomplete ({} episodes on {} wanted)", name,
                results_path, p.eval_episodes, fmt::join(c.eval_tasks, ", "));
    results_doc = core::ReadJsonFile(results_path);
    const uint64_t seed_base = results_doc.value("seed_base", uint64_t(0));
    MUVLA_CHECK(seed_base == eval::kEvalSeedBase,
                "release {}: {} was evaluated on seeds from {}, not the protocol's {} + i "
                "(validation results are for recipe decisions; evaluate again without "
                "--validation)", name, results_path, seed_base, eval::kEvalSeedBase);
    const std::string sha = results_doc.at("checkpoint").value("weights_sha256", "");
    MUVLA_CHECK(sha == model_sha, "release {}: {} evaluated weights {}, the run's are {}", name,
                results_path, sha.substr(0, 12), model_sha.substr(0, 12));
    nlohmann::json success = nlohmann::json::object();
    for (auto it = results_doc["tasks"].begin(); it != results_doc["tasks"].end(); ++it)
      success[it.key()] = it.value().at("success_rate");
    results = {{"file", "results.json"},
               {"protocol", fmt::format("benchmark protocol: episode i seeded {} + i, success_once",
                                        eval::kEvalSeedBase)},
               {"episodes_per_task", results_doc.at("episodes_per_task")},
               {"eval_mode", results_doc.value("eval_mode", "receding")},
               {"chunk", results_doc.value("chunk", 1)},
               {"success", success},
               {"mean_success_rate", results_doc.at("mean_success_rate")}};
  }

  // the run's files into <dir>/<name>.tmp.<pid>, then renamed over <dir>/<name>
  const std::string dest = RunDir(name);
  const std::string tmp = fmt::format("{}.tmp.{}", dest, getpid());
  fs::remove_all(tmp);
  core::MakeDirs(tmp);
  // the partial copy goes when anything below fails (after the rename there is none left)
  struct RemoveOnExit {
    std::string path;
    ~RemoveOnExit() {
      std::error_code ec;
      fs::remove_all(path, ec);
    }
  } const guard{tmp};
  for (const char* f : {"model.safetensors", "config.json", "stats.json", "tokenizer.json"})
    fs::copy_file(ck + "/" + f, tmp + "/" + f);
  const nlohmann::json trainer = core::ReadJsonFile(ck + "/trainer.json");  // without loader state
  core::WriteFileAtomic(tmp + "/trainer.json",
                        nlohmann::json({{"format", trainer.at("format")},
                                        {"format_version", trainer.at("format_version")},
                                        {"step", trainer.at("step")}})
                                .dump(2) +
                            "\n");
  for (const char* f : {"run_config.json", "cost.json", "provenance.json"}) {
    MUVLA_CHECK(core::FileExists(run_dir + "/" + f), "release {}: {}/{} is missing", name, run_dir, f);
    fs::copy_file(run_dir + "/" + f, tmp + "/" + f);
  }
  if (c.evaluate) fs::copy_file(results_path, tmp + "/results.json");
  nlohmann::json files = nlohmann::json::object();
  int64_t bytes = 0;
  for (const auto& f : fs::directory_iterator(tmp)) {
    const int64_t n = int64_t(fs::file_size(f.path()));
    bytes += n;
    files[f.path().filename().string()] = {{"sha256", core::Sha256File(f.path().string())},
                                           {"bytes", n}};
  }
  MUVLA_CHECK(bytes <= kMaxRunBytes, "release {}: {} bytes, over the {} MiB a released run may have",
              name, bytes, kMaxRunBytes >> 20);

  const nlohmann::json cost = core::ReadJsonFile(run_dir + "/cost.json");
  const nlohmann::json provenance = core::ReadJsonFile(run_dir + "/provenance.json");
  const nlohmann::json& processes = provenance.at("processes");
  MUVLA_CHECK(processes.is_array() && !processes.empty(), "release {}: {}/provenance.json lists no "
              "process", name, run_dir);
  nlohmann::json commits = nlohmann::json::array();
  bool dirty = false;
  for (const nlohmann::json& pr : processes) {
    if (std::find(commits.begin(), commits.end(), pr.at("commit")) == commits.end())
      commits.push_back(pr.at("commit"));
    dirty = dirty || pr.value("dirty", true);
  }
  nlohmann::json entry = {
      {"preset", p.name},
      {"condition", c.name},
      {"command", fmt::format("muvla reproduce --preset {} --out DIR --conditions {}", p.name,
                              c.name)},
      {"train_command", processes[0].at("command")},
      {"commit", processes[0].at("commit")},
      {"commits", commits},
      {"dirty", dirty},
      {"init", init},
      {"data", {{"tasks", TrainTasks(p, c)}, {"collect", collect}}},
      {"auxiliary", {{"run", own}, {"chain", chain}}},
      {"training",
       {{"steps", steps},
        {"batches", cost.value("batches", int64_t(-1))},
        {"samples", cost.value("samples", int64_t(-1))},
        {"train_seconds", cost.value("train_seconds", -1.0)},
        {"wall_seconds", cost.value("wall_seconds", -1.0)},
        {"peak_rss_mib", cost.value("peak_rss_mib", -1.0)},
        {"threads", cost.value("threads", -1)},
        {"blas_threads", cost.value("blas_threads", -1)},
        {"processes", cost.value("sessions", int(processes.size()))}}},
      {"bytes", bytes},
      {"files", files},
      {"results", results},
  };
  fs::remove_all(dest);
  core::MakeDirs(fs::path(dest).parent_path().string());
  fs::rename(tmp, dest);
  manifest_["runs"][name] = entry;
  Save();
}

std::string MatchingRelease(const Release& release, const Preset& p, const Condition& c,
                            std::string* why_not) {
  const std::string name = p.name + "/" + c.name;
  const nlohmann::json* e = release.Find(name);
  auto no = [&](const std::string& why) {
    if (why_not != nullptr) *why_not = why;
    return std::string();
  };
  if (e == nullptr) return no("");
  const std::string dir = release.RunDir(name);
  if (!core::FileExists(dir + "/model.safetensors") ||
      core::Sha256File(dir + "/model.safetensors") != ModelSha(*e))
    return no(fmt::format("{}/model.safetensors is missing or not the manifest's", dir));
  const nlohmann::json config = core::ReadJsonFile(dir + "/config.json");
  std::string diff = FirstDifference(ExpectedConfig(p, c), RunIdentity(config));
  if (!diff.empty()) return no("config " + diff);
  diff = FirstDifference(CollectRequests(p, c), e->at("data").at("collect"));
  if (!diff.empty()) return no("demonstrations " + diff);
  if (!c.init.empty()) {
    const std::string init_name = p.name + "/" + c.init;
    const nlohmann::json& init = e->at("init");
    if (!init.is_object() || init.value("name", "") != init_name)
      return no(fmt::format("it does not start from {}", init_name));
    const nlohmann::json* ie = release.Find(init_name);
    if (ie == nullptr || ModelSha(*ie) != init.value("model_sha256", ""))
      return no(fmt::format("the released {} is not the one it started from", init_name));
    const Condition* ic = FindByName(p.conditions, c.init);
    std::string why;
    if (ic == nullptr || MatchingRelease(release, p, *ic, &why).empty())
      return no(fmt::format("its init {} does not match: {}", init_name, why));
  } else if (!e->at("init").is_null()) {
    return no("the release starts from another run, the preset from scratch");
  }
  return dir;
}

ReleaseCheck CheckRelease(const Release& release, bool query) {
  ReleaseCheck check;
  int64_t total = 0;
  auto problem = [&](const std::string& s) { check.problems.push_back(s); };
  for (auto it = release.runs().begin(); it != release.runs().end(); ++it) {
    const std::string& name = it.key();
    const nlohmann::json& e = it.value();
    const std::string dir = release.RunDir(name);
    const size_t problems_before = check.problems.size();
    ++check.runs;
    // files: present, hashed as listed, and nothing else
    int64_t bytes = 0;
    std::set<std::string> listed;
    for (auto f = e["files"].begin(); f != e["files"].end(); ++f) {
      listed.insert(f.key());
      const std::string path = dir + "/" + f.key();
      if (!core::FileExists(path)) {
        problem(fmt::format("{}: missing", path));
        continue;
      }
      bytes += int64_t(fs::file_size(path));
      const std::string sha = core::Sha256File(path);
      if (sha != f.value().value("sha256", ""))
        problem(fmt::format("{}: sha256 {} but the manifest says {}", path, sha,
                            f.value().value("sha256", "")));
    }
    if (fs::is_directory(dir)) {
      for (const auto& f : fs::directory_iterator(dir))
        if (listed.count(f.path().filename().string()) == 0)
          problem(fmt::format("{}: not in the manifest", f.path().string()));
    }
    total += bytes;
    if (bytes > kMaxRunBytes)
      problem(fmt::format("{}: {} bytes, over the {} MiB a released run may have", dir, bytes,
                          kMaxRunBytes >> 20));
    // init: a released run, with the weights recorded
    const nlohmann::json& init = e["init"];
    if (!init.is_null()) {
      const nlohmann::json* ie = release.Find(init.value("name", ""));
      if (ie == nullptr)
        problem(fmt::format("{}: init '{}' is not released", name, init.value("name", "")));
      else if (ModelSha(*ie) != init.value("model_sha256", ""))
        problem(fmt::format("{}: init {} has weights {}, it started from {}", name,
                            init.value("name", ""), ModelSha(*ie).substr(0, 12),
                            init.value("model_sha256", "").substr(0, 12)));
    }
    // results: the file agrees with the manifest
    const nlohmann::json& res = e["results"];
    std::string first_task;
    if (!res.is_null()) {
      const std::string path = dir + "/" + res.value("file", "results.json");
      if (!core::FileExists(path)) {
        problem(fmt::format("{}: missing (the manifest lists results)", path));
      } else {
        const nlohmann::json doc = core::ReadJsonFile(path);
        const std::string sha = doc.at("checkpoint").value("weights_sha256", "");
        if (sha != ModelSha(e))
          problem(fmt::format("{}: evaluated weights {}, the released model is {}", path,
                              sha.substr(0, 12), ModelSha(e).substr(0, 12)));
        if (doc.value("episodes_per_task", -1) != res.value("episodes_per_task", -2))
          problem(fmt::format("{}: {} episodes per task, the manifest says {}", path,
                              doc.value("episodes_per_task", -1), res.value("episodes_per_task", -2)));
        nlohmann::json success = nlohmann::json::object();
        for (auto t = doc["tasks"].begin(); t != doc["tasks"].end(); ++t)
          success[t.key()] = t.value().at("success_rate");
        const std::string diff =
            FirstDifference(res.at("success"), success, "success", "manifest", "file");
        if (!diff.empty())
          problem(fmt::format("{}: disagrees with the manifest: {}", path, diff));
        if (!success.empty()) first_task = success.begin().key();
      }
    }
    if (first_task.empty() && !e["data"].value("tasks", nlohmann::json::array()).empty())
      first_task = e["data"]["tasks"][0].get<std::string>();
    // the model answers one query with a finite action
    if (query && check.problems.size() == problems_before && !first_task.empty()) {
      try {
        auto ck = std::make_shared<train::LoadedCheckpoint>(train::LoadCheckpoint(dir));
        eval::VlaPolicy policy(ck, eval::VlaPolicyOptions{});
        auto task = sim::MakeTask(first_task);
        const core::Observation obs = task->Reset(eval::kEvalSeedBase);
        policy.Reset(1);
        policy.BeginEpisode(0);
        const std::vector<core::Action> act = policy.Act({eval::PolicyInput{0, &obs, nullptr}});
        if (act.size() != 1 || !std::all_of(act[0].begin(), act[0].end(),
                                            [](float v) { return std::isfinite(v); }))
          problem(fmt::format("{}: the model's action on {} is not finite", dir, first_task));
        ++check.queried;
      } catch (const std::exception& ex) {
        problem(fmt::format("{}: does not load or answer: {}", dir, ex.what()));
      }
    }
  }
  if (total > kMaxReleaseBytes)
    problem(fmt::format("{}: {} bytes of released runs, over the {} MiB budget", release.dir(), total,
                        kMaxReleaseBytes >> 20));
  return check;
}

int64_t TrainedSteps(const std::string& run_dir) {
  if (!core::FileExists(run_dir + "/latest") && !core::FileExists(run_dir + "/trainer.json"))
    return -1;  // neither a run directory with a checkpoint nor a checkpoint (a released run)
  const std::string ck = train::ResolveCheckpoint(run_dir);
  return nlohmann::json::parse(core::ReadFile(ck + "/trainer.json")).value("step", int64_t(-1));
}

}  // namespace muvla::cli
