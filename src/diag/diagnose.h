// `muvla diagnose`: the paper's analysis of how the memory is used (RQ2, RQ3), on trained
// checkpoints, with no training. One directory per diagnose run:
//   DIR/diagnose.json            what was asked (checkpoints by weights SHA-256, tasks, seeds,
//                                episodes, sweeps); a rerun with the same --out resumes, one
//                                asking anything else is refused (a directory never mixes runs)
//   DIR/<diagnostic>/...         each diagnostic's numbers (JSON, CSV), one file per evaluated
//                                condition, written atomically when it completes (the resume
//                                unit)
//   DIR/report.html              the report (diag/report.h), rebuilt after every diagnostic
//   DIR/report.txt, summary.json its tables as text, and every diagnostic's numbers
//   DIR/videos/*.mp4             one rollout per intervention for a chosen episode
// The diagnostics are a registry (diagnostics/registry.cc), one file each.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "diag/recorder.h"
#include "diag/report.h"
#include "eval/vla_policy.h"

namespace muvla::diag {

struct DiagnoseConfig {
  std::vector<std::string> checkpoints;  // run directories / released runs
  std::vector<std::string> tasks;        // registry ids
  int episodes = 100;                    // per condition (the benchmark protocol's 100)
  uint64_t seed_base = eval::kEvalSeedBase;  // or eval::kValidationSeedBase
  std::string out;
  int num_envs = 25;                     // environments answered per forward
  int env_threads = 0;
  std::vector<int> chunks{1, 2, 4, 8};
  std::vector<int> phase_lengths{3, 5, 10, 20, 50, 100};
  int phase_episodes = 50;               // per phase length (long episodes)
  std::vector<int> ood_colours{0, 1, 2, 3, 4, 5};
  int probe_episodes = 200;              // recorded episodes for the linear probe
  std::vector<std::string> only;         // run only these diagnostics (empty: all)
  bool videos = true;
  std::string command;                   // the command line, for the report
};

// One checkpoint under diagnosis.
struct DiagnoseRun {
  std::string label;   // the run's name (its directory's name)
  std::string path;    // as given
  std::unique_ptr<eval::VlaPolicy> policy;
  nlohmann::json describe;  // checkpoint, condition, the auxiliary signals of its training
  int memory_tokens() const { return policy->checkpoint().model_config.memory_tokens; }
};

// Success of one evaluated condition.
struct ConditionResult {
  int episodes = 0;
  double success_rate = 0;
  double ci_low = 0, ci_high = 0;  // Wilson 95 % interval
  double seconds = 0;
  nlohmann::json extra;            // e.g. chosen_correct, donor-follow rate
  nlohmann::json ToJson() const;
  static ConditionResult FromJson(const nlohmann::json& j);
};

// The success of recorded episodes; extra: per episode "success", "target" (info, or -1) and
// "chosen" (ChosenCandidate), and the mean "chosen_correct" where the task records it.
ConditionResult Summarize(const std::vector<EpisodeTrace>& traces, double seconds);

class DiagnoseContext {
 public:
  explicit DiagnoseContext(DiagnoseConfig config);
  const DiagnoseConfig& config() const { return config_; }
  std::vector<DiagnoseRun>& runs() { return runs_; }
  const std::vector<DiagnoseRun>& runs() const { return runs_; }
  const std::string& out() const { return config_.out; }
  std::vector<uint64_t> Seeds(int episodes, uint64_t offset = 0) const;
  // A rollout of `task` with `params` over the configured environments and threads.
  eval::RolloutConfig Rollout(const std::string& task, const sim::TaskParams& params = {}) const;
  // {"run", "task", "memory_tokens"}: what every per-(run, task) JSON starts with.
  nlohmann::json Tag(int run, const std::string& task) const;

  // The baseline (no intervention) episodes of `run` on `task` on the protocol seeds with
  // memory and attention recorded; run once per process, kept in memory.
  const std::vector<EpisodeTrace>& Baseline(int run, const std::string& task);
  double BaselineSeconds(int run, const std::string& task) const;

  // Evaluates a condition (or reads it back): `name` is its file under DIR (JSON).
  ConditionResult Evaluate(const std::string& name, int run, const std::string& task,
                           const sim::TaskParams& params, int chunk, Intervention intervention,
                           int episodes, const std::vector<torch::Tensor>& donors = {});
  // Reads DIR/<name> when present, else computes, writes atomically and returns it.
  nlohmann::json Cached(const std::string& name, const std::function<nlohmann::json()>& compute);
  // Writes DIR/<name> (atomically; text as given).
  void WriteText(const std::string& name, const std::string& text) const;
  // The chunk a run's policy executes (options are fixed per policy: one policy per chunk).
  eval::VlaPolicy* Policy(int run, int chunk);

 private:
  DiagnoseConfig config_;
  std::vector<DiagnoseRun> runs_;
  std::map<std::pair<int, int>, std::unique_ptr<eval::VlaPolicy>> chunked_;
  std::map<std::pair<int, std::string>, std::vector<EpisodeTrace>> baselines_;
  std::map<std::pair<int, std::string>, double> baseline_seconds_;
};

// One diagnostic: computes its numbers (resumable through the context's files) and adds its
// section to the report.
struct Diagnostic {
  std::string name;   // directory and --only name
  std::string title;
  std::function<nlohmann::json(DiagnoseContext&)> run;
  std::function<ReportSection(const DiagnoseContext&, const nlohmann::json&)> section;
};
const std::vector<Diagnostic>& Diagnostics();

// Runs every diagnostic (or config.only) and writes the report; returns the summary (each
// diagnostic's JSON by name).
nlohmann::json RunDiagnose(const DiagnoseConfig& config);

// Helpers shared by the diagnostics.
// 1 - cos(a, b) of two tensors flattened (0 when both are zero).
double CosineDistance(const torch::Tensor& a, const torch::Tensor& b);
// Wilson 95 % interval of k successes in n.
std::pair<double, double> WilsonInterval(int successes, int n);
// The candidate the TCP came closest to during phase "act" (object k's place from the episode's
// info "object<k>_x/y/z"), or -1 when the task records no places.
int ChosenCandidate(const EpisodeTrace& trace);
std::string Fixed(double v, int digits = 2);

}  // namespace muvla::diag
