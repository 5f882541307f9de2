#include "diag/diagnose.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

#include <fmt/format.h>

#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "core/log.h"
#include "core/progress.h"
#include "train/loss_terms.h"

namespace muvla::diag {

namespace fs = std::filesystem;

std::string Fixed(double v, int digits) {
  if (!std::isfinite(v)) return "–";
  return fmt::format("{:.{}f}", v, digits);
}

double CosineDistance(const torch::Tensor& a, const torch::Tensor& b) {
  torch::Tensor x = a.flatten().to(torch::kFloat64), y = b.flatten().to(torch::kFloat64);
  const double nx = x.norm().item<double>(), ny = y.norm().item<double>();
  if (nx == 0 && ny == 0) return 0.0;
  if (nx == 0 || ny == 0) return 1.0;
  return 1.0 - x.dot(y).item<double>() / (nx * ny);
}

std::pair<double, double> WilsonInterval(int k, int n) {
  if (n <= 0) return {std::nan(""), std::nan("")};
  const double z = 1.959963984540054, p = double(k) / n;
  const double den = 1 + z * z / n;
  const double centre = (p + z * z / (2.0 * n)) / den;
  const double half = z * std::sqrt(p * (1 - p) / n + z * z / (4.0 * n * n)) / den;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

int ChosenCandidate(const EpisodeTrace& trace) {
  const auto& info = trace.record.info;
  std::vector<std::array<double, 3>> places;
  for (int k = 0;; ++k) {
    const std::string p = "object" + std::to_string(k) + "_";
    if (!info.count(p + "x")) break;
    places.push_back({info.at(p + "x"), info.at(p + "y"), info.at(p + "z")});
  }
  if (places.empty()) return -1;
  std::vector<double> closest(places.size(), std::numeric_limits<double>::infinity());
  for (const StepTrace& s : trace.steps) {
    if (s.phase != "act") continue;
    for (size_t k = 0; k < places.size(); ++k) {
      double d = 0;
      for (int c = 0; c < 3; ++c) d += std::pow(double(s.tcp[size_t(c)]) - places[k][size_t(c)], 2);
      closest[k] = std::min(closest[k], std::sqrt(d));
    }
  }
  if (!std::isfinite(*std::min_element(closest.begin(), closest.end()))) return -1;
  return int(std::min_element(closest.begin(), closest.end()) - closest.begin());
}

ConditionResult Summarize(const std::vector<EpisodeTrace>& traces, double seconds) {
  ConditionResult r;
  r.episodes = int(traces.size());
  int wins = 0, chosen_n = 0;
  double chosen = 0;
  nlohmann::json chosen_list = nlohmann::json::array(), targets = nlohmann::json::array(),
                 success = nlohmann::json::array();
  for (const EpisodeTrace& t : traces) {
    wins += t.record.success_once ? 1 : 0;
    if (t.record.outcome.count("chosen_correct")) {
      chosen += t.record.outcome.at("chosen_correct");
      ++chosen_n;
    }
    chosen_list.push_back(ChosenCandidate(t));
    targets.push_back(t.record.info.count("target") ? int(t.record.info.at("target")) : -1);
    success.push_back(t.record.success_once ? 1 : 0);
  }
  r.success_rate = r.episodes ? double(wins) / r.episodes : 0.0;
  std::tie(r.ci_low, r.ci_high) = WilsonInterval(wins, r.episodes);
  r.seconds = seconds;
  r.extra = {{"chosen", chosen_list}, {"target", targets}, {"success", success}};
  if (chosen_n) r.extra["chosen_correct"] = chosen / chosen_n;
  return r;
}

nlohmann::json ConditionResult::ToJson() const {
  return {{"episodes", episodes}, {"success_rate", success_rate}, {"ci95", {ci_low, ci_high}},
          {"seconds", seconds},   {"extra", extra.is_null() ? nlohmann::json::object() : extra}};
}

ConditionResult ConditionResult::FromJson(const nlohmann::json& j) {
  ConditionResult r;
  r.episodes = j.at("episodes").get<int>();
  r.success_rate = j.at("success_rate").get<double>();
  r.ci_low = j.at("ci95").at(0).get<double>();
  r.ci_high = j.at("ci95").at(1).get<double>();
  r.seconds = j.at("seconds").get<double>();
  r.extra = j.value("extra", nlohmann::json::object());
  return r;
}

namespace {

// The privileged signals of the run's training, and of the chain it was fine-tuned from when a
// release manifest above it records them.
nlohmann::json DescribeRun(const eval::VlaPolicy& policy, const std::string& path) {
  const train::LoadedCheckpoint& ck = policy.checkpoint();
  nlohmann::json d;
  d["checkpoint"] = eval::CheckpointJson(ck, path);
  const nlohmann::json config = eval::CheckpointConfigJson(ck);
  d["auxiliary"] = train::AuxiliarySignals(config.value("train", nlohmann::json::object()));
  d["memory_tokens"] = ck.model_config.memory_tokens;
  d["write_rule"] = ck.train_config.write_rule;
  d["tbptt_k"] = ck.train_config.tbptt_k;
  d["ema_alpha"] = ck.train_config.ema_alpha;
  const nlohmann::json run_config = eval::CheckpointRunConfigJson(ck);
  d["condition"] = run_config.is_object() ? run_config.value("name", "") : "";
  // a released run: models/manifest.json above it names its chain's signals and results
  fs::path dir = fs::absolute(ck.dir);
  for (fs::path up = dir.parent_path(); !up.empty() && up != up.root_path(); up = up.parent_path()) {
    const fs::path manifest = up / "manifest.json";
    if (!core::FileExists(manifest.string())) continue;
    const nlohmann::json m = core::ReadJsonFile(manifest.string());
    if (m.value("format", "") != "muvla-release-manifest") continue;
    const std::string rel = fs::relative(dir, up).generic_string();
    if (m.contains("runs") && m["runs"].contains(rel)) {
      d["release"] = rel;
      d["auxiliary_chain"] = m["runs"][rel].value("auxiliary", nlohmann::json::object())
                                 .value("chain", nlohmann::json());
    }
    break;
  }
  const std::string results = (fs::path(ck.dir) / "results.json").string();
  if (core::FileExists(results)) d["released_results"] = core::ReadJsonFile(results).value(
      "tasks", nlohmann::json::object());
  return d;
}

nlohmann::json Identity(const DiagnoseConfig& c, const std::vector<DiagnoseRun>& runs) {
  nlohmann::json ck = nlohmann::json::array();
  for (const DiagnoseRun& r : runs)
    ck.push_back({{"label", r.label}, {"weights_sha256", r.describe["checkpoint"]["weights_sha256"]}});
  return {{"format", "muvla-diagnose"}, {"format_version", 1},
          {"checkpoints", ck},          {"tasks", c.tasks},
          {"episodes", c.episodes},     {"seed_base", c.seed_base},
          {"num_envs", c.num_envs},     {"chunks", c.chunks},
          {"phase_lengths", c.phase_lengths}, {"phase_episodes", c.phase_episodes},
          {"ood_colours", c.ood_colours}, {"probe_episodes", c.probe_episodes}};
}

}  // namespace

DiagnoseContext::DiagnoseContext(DiagnoseConfig config) : config_(std::move(config)) {
  MUVLA_CHECK(!config_.checkpoints.empty(), "diagnose: no --checkpoint given");
  MUVLA_CHECK(!config_.tasks.empty(), "diagnose: no --tasks given");
  MUVLA_CHECK(!config_.out.empty(), "diagnose: no --out given");
  MUVLA_CHECK(config_.episodes >= 2, "diagnose: --episodes {} (need at least 2)", config_.episodes);
  MUVLA_CHECK(config_.num_envs >= 1, "diagnose: --envs {} (need at least 1)", config_.num_envs);
  for (const std::string& t : config_.tasks) sim::FindTask(t);  // unknown names fail here
  for (const std::string& path : config_.checkpoints) {
    DiagnoseRun r;
    r.path = path;
    r.policy = eval::LoadVlaPolicy(path, {});
    r.label = fs::path(r.policy->checkpoint().dir).filename().string();
    if (r.label.rfind("step_", 0) == 0 || r.label.rfind("step-", 0) == 0)
      r.label = fs::path(r.policy->checkpoint().dir).parent_path().filename().string();
    for (const DiagnoseRun& o : runs_)
      MUVLA_CHECK(o.label != r.label, "diagnose: two checkpoints are named '{}' ({} and {})",
                  r.label, o.path, path);
    r.describe = DescribeRun(*r.policy, path);
    runs_.push_back(std::move(r));
  }
  core::MakeDirs(config_.out);
  const std::string id_file = config_.out + "/diagnose.json";
  const nlohmann::json id = Identity(config_, runs_);
  if (core::FileExists(id_file)) {
    const nlohmann::json have = core::ReadJsonFile(id_file);
    for (auto it = id.begin(); it != id.end(); ++it)
      MUVLA_CHECK(have.contains(it.key()) && have[it.key()] == it.value(),
                  "diagnose: {} holds another diagnose run ({}: {} there, {} asked); use a new "
                  "--out", config_.out, it.key(),
                  have.contains(it.key()) ? have[it.key()].dump() : "absent", it.value().dump());
  } else {
    core::WriteFileAtomic(id_file, id.dump(1) + "\n");
  }
}

std::vector<uint64_t> DiagnoseContext::Seeds(int episodes, uint64_t offset) const {
  return eval::BenchmarkSeeds(episodes, config_.seed_base + offset);
}

eval::RolloutConfig DiagnoseContext::Rollout(const std::string& task,
                                             const sim::TaskParams& params) const {
  eval::RolloutConfig rc;
  rc.task = task;
  rc.params = params;
  rc.num_envs = config_.num_envs;
  rc.env_threads = config_.env_threads;
  return rc;
}

nlohmann::json DiagnoseContext::Tag(int run, const std::string& task) const {
  return {{"run", runs_.at(size_t(run)).label}, {"task", task},
          {"memory_tokens", runs_[size_t(run)].memory_tokens()}};
}

eval::VlaPolicy* DiagnoseContext::Policy(int run, int chunk) {
  if (chunk == 1) return runs_.at(size_t(run)).policy.get();
  auto& p = chunked_[{run, chunk}];
  if (!p) {
    eval::VlaPolicyOptions o;
    o.chunk_exec = chunk;
    p = std::make_unique<eval::VlaPolicy>(
        std::make_shared<train::LoadedCheckpoint>(train::LoadCheckpoint(runs_[size_t(run)].path)), o);
  }
  return p.get();
}

const std::vector<EpisodeTrace>& DiagnoseContext::Baseline(int run, const std::string& task) {
  auto key = std::make_pair(run, task);
  auto it = baselines_.find(key);
  if (it != baselines_.end()) return it->second;
  const eval::RolloutConfig rc = Rollout(task);
  DiagOptions o;
  o.record_memory = true;
  o.record_attention = true;
  const auto start = std::chrono::steady_clock::now();
  auto traces = RunRecorded(rc, Policy(run, 1), o, Seeds(config_.episodes),
                            fmt::format("diagnose: baseline {} {}", runs_[size_t(run)].label, task));
  baseline_seconds_[key] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return baselines_[key] = std::move(traces);
}

double DiagnoseContext::BaselineSeconds(int run, const std::string& task) const {
  auto it = baseline_seconds_.find({run, task});
  return it == baseline_seconds_.end() ? std::nan("") : it->second;
}

nlohmann::json DiagnoseContext::Cached(const std::string& name,
                                       const std::function<nlohmann::json()>& compute) {
  const std::string file = config_.out + "/" + name;
  if (core::FileExists(file)) return core::ReadJsonFile(file);
  // as it reads back (NaN is written as null)
  nlohmann::json j = nlohmann::json::parse(compute().dump());
  WriteText(name, j.dump(1) + "\n");
  return j;
}

void DiagnoseContext::WriteText(const std::string& name, const std::string& text) const {
  const std::string file = config_.out + "/" + name;
  core::MakeDirs(fs::path(file).parent_path().string());
  core::WriteFileAtomic(file, text);
}

ConditionResult DiagnoseContext::Evaluate(const std::string& name, int run, const std::string& task,
                                          const sim::TaskParams& params, int chunk,
                                          Intervention intervention, int episodes,
                                          const std::vector<torch::Tensor>& donors) {
  nlohmann::json j = Cached(name, [&] {
    const eval::RolloutConfig rc = Rollout(task, params);
    DiagOptions o;
    o.intervention = intervention;
    o.donor_memory = donors;
    const auto start = std::chrono::steady_clock::now();
    std::vector<EpisodeTrace> traces =
        RunRecorded(rc, Policy(run, chunk), o, Seeds(episodes), "diagnose: " + name);
    ConditionResult r = Summarize(traces, std::chrono::duration<double>(
        std::chrono::steady_clock::now() - start).count());
    LOG_INF("diagnose: {}: SR {:.2f} [{:.2f}, {:.2f}]", name, r.success_rate, r.ci_low, r.ci_high);
    nlohmann::json out = r.ToJson();
    out["run"] = runs_[size_t(run)].label;
    out["task"] = task;
    out["params"] = eval::TaskParamsJson(params);
    out["chunk"] = chunk;
    out["intervention"] = InterventionName(intervention);
    return out;
  });
  return ConditionResult::FromJson(j);
}

nlohmann::json RunDiagnose(const DiagnoseConfig& config) {
  DiagnoseContext ctx(config);
  for (const std::string& o : config.only) {
    bool known = false;
    std::string names;
    for (const Diagnostic& d : Diagnostics()) {
      known = known || d.name == o;
      names += (names.empty() ? "" : ", ") + d.name;
    }
    MUVLA_CHECK(known, "diagnose: unknown diagnostic '{}' (known: {})", o, names);
  }
  Report report;
  report.title = "muvla diagnose: how the memory is used";
  for (const DiagnoseRun& r : ctx.runs()) {
    const nlohmann::json& aux = r.describe.contains("auxiliary_chain") &&
                                        !r.describe["auxiliary_chain"].is_null()
                                    ? r.describe["auxiliary_chain"]
                                    : r.describe["auxiliary"];
    auto list = [&](const char* kind) {
      std::string s;
      for (const auto& k : aux.value(kind, nlohmann::json::array()))
        s += (s.empty() ? "" : ", ") + k.get<std::string>();
      return s.empty() ? std::string("none") : s;
    };
    report.meta.push_back(
        {r.label, fmt::format("{} — m = {}, {}, weights {}…; privileged "
                              "training signals: perception: {}; what to remember: {}",
                              r.path, r.memory_tokens(),
                              r.describe["write_rule"] == "ema"
                                  ? fmt::format("EMA write (α = {:.3g})", r.describe["ema_alpha"].get<double>())
                                  : fmt::format("TBPTT (K = {})", r.describe["tbptt_k"].get<int>()),
                              r.describe["checkpoint"]["weights_sha256"].get<std::string>().substr(0, 12),
                              list("perception"), list("answer"))});
  }
  std::string tasks;
  for (const std::string& t : config.tasks) tasks += (tasks.empty() ? "" : ", ") + t;
  report.meta.push_back({"tasks", tasks});
  report.meta.push_back(
      {"seeds", fmt::format("{} + i ({})", config.seed_base,
                            config.seed_base == eval::kEvalSeedBase ? "the benchmark protocol's"
                                                                    : "validation")});
  report.meta.push_back({"command", config.command});

  nlohmann::json summary = nlohmann::json::object();
  const auto start = std::chrono::steady_clock::now();
  const auto& all = Diagnostics();
  int done = 0;
  for (const Diagnostic& d : all) {
    ++done;
    if (!config.only.empty() &&
        std::find(config.only.begin(), config.only.end(), d.name) == config.only.end())
      continue;
    LOG_INF("diagnose: [{}/{}] {} ({} so far)", done, all.size(), d.title,
                   core::FormatDuration(std::chrono::duration<double>(
                       std::chrono::steady_clock::now() - start).count()));
    nlohmann::json j = nlohmann::json::parse(d.run(ctx).dump());  // NaN as null, as on disk
    summary[d.name] = j;
    ReportSection s = d.section(ctx, j);
    if (s.id.empty()) s.id = d.name;
    if (s.command.empty()) s.command = config.command;
    report.sections.push_back(std::move(s));
    WriteReport(config.out + "/report.html", report);  // a partial report after every section
  }
  ctx.WriteText("summary.json", summary.dump(1) + "\n");
  ctx.WriteText("report.txt", RenderReportText(report));
  return summary;
}

}  // namespace muvla::diag
