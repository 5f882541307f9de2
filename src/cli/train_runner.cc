#include "cli/train_runner.h"

#include <sys/resource.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <utility>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <torch/torch.h>

#include "cli/run_config.h"
#include "core/build_info.h"
#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "core/process.h"
#include "data/dataset.h"
#include "model/tokenizer.h"
#include "train/checkpoint.h"
#include "train/trainer.h"

namespace muvla::cli {

namespace {

namespace fs = std::filesystem;

// Seconds of optimizer steps 1..`steps` in <out>/metrics.jsonl (the last record of a step wins:
// a resumed run re-logs the steps after its checkpoint).
double TrainSeconds(const std::string& out, int64_t steps) {
  std::ifstream in(out + "/metrics.jsonl");
  std::map<int64_t, double> seconds;
  std::string line;
  while (std::getline(in, line)) {
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (!j.is_object() || !j.contains("step") || !j.contains("seconds")) continue;  // torn line
    const int64_t step = j["step"].get<int64_t>();
    if (step <= steps) seconds[step] = j["seconds"].get<double>();
  }
  double sum = 0;
  for (const auto& [step, s] : seconds) sum += s;
  return sum;
}

// What the processes before this one spent on a run (<out>/cost.json; zeros without one).
struct TrainingCost {
  double wall_seconds = 0;
  double peak_rss_mib = 0;
  int sessions = 0;
};

TrainingCost ReadTrainingCost(const std::string& out) {
  TrainingCost c;
  const std::string path = out + "/cost.json";
  if (!core::FileExists(path)) return c;
  const nlohmann::json old =
      nlohmann::json::parse(core::ReadFile(path), nullptr, /*allow_exceptions=*/false);
  if (old.is_object()) {
    c.wall_seconds = old.value("wall_seconds", 0.0);
    c.peak_rss_mib = old.value("peak_rss_mib", 0.0);
    c.sessions = old.value("sessions", 0);
  }
  return c;
}

// <out>/cost.json: what the run cost so far, over every process that trained it: `before`
// (the earlier processes) plus this one's `session_wall_s` and peak memory.
void WriteTrainingCost(const RunConfig& rc, const TrainingCost& before, int64_t steps,
                       double session_wall_s) {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  const double rss_mib = double(ru.ru_maxrss) / 1024.0;  // Linux: kilobytes
  const int64_t batches = rc.train.BatchesOf(steps);  // per rank
  const char* wait_policy = std::getenv("OMP_WAIT_POLICY");
  nlohmann::json j = {
      {"format", "muvla-train-cost"},
      {"steps", steps},
      {"batches", batches},
      {"samples", batches * rc.train.batch},
      {"train_seconds", TrainSeconds(rc.train.out, steps)},
      {"wall_seconds", before.wall_seconds + session_wall_s},
      {"peak_rss_mib", std::max(before.peak_rss_mib, rss_mib)},
      {"sessions", before.sessions + 1},
      {"threads", at::get_num_threads()},
      {"blas_threads", core::BlasThreads()},
      // how its OpenMP threads waited (core::ReexecWithPassiveThreadWaits): PASSIVE by default
      {"omp_wait_policy", wait_policy ? wait_policy : "unset"},
  };
  core::WriteFileAtomic(rc.train.out + "/cost.json", j.dump(2) + "\n");
}

// <out>/provenance.json: appends one entry for this process (what trained the run, and from
// which source), keeping the entries of the processes before it.
void AppendProvenance(const TrainRequest& args, const std::string& out) {
  const std::string path = out + "/provenance.json";
  nlohmann::json doc = {{"format", "muvla-train-provenance"}, {"processes", nlohmann::json::array()}};
  if (core::FileExists(path)) {
    const nlohmann::json old =
        nlohmann::json::parse(core::ReadFile(path), nullptr, /*allow_exceptions=*/false);
    if (old.is_object() && old.contains("processes") && old["processes"].is_array())
      doc["processes"] = old["processes"];
  }
  std::string command = "muvla";
  for (const std::string& a : TrainCommandArgs(args, args.threads))
    command += " " + core::ShellQuote(a);
  doc["processes"].push_back({{"command", command},
                              {"commit", core::BuildCommit()},
                              {"dirty", core::BuildDirty()},
                              {"started", core::UtcTimestamp()}});
  core::WriteFileAtomic(path, doc.dump(2) + "\n");
}

// What a run directory holds: its complete checkpoints (step-<N>, ascending), the other entries
// a training run writes, and anything else.
struct RunDirContents {
  std::vector<std::pair<int64_t, std::string>> checkpoints;  // (step, directory name)
  std::vector<std::string> run_entries;  // every entry a run writes, checkpoints included
  std::vector<std::string> foreign;      // entries no run writes
  bool empty() const { return run_entries.empty(); }
};

RunDirContents InspectRunDir(const std::string& out) {
  static const std::regex kStep(R"(step-(\d+))");
  static const std::regex kRunEntry(
      R"((latest|metrics\.jsonl|cost\.json|provenance\.json|run_config\.json|step-\d+)(\.tmp\.\d+)?|\.step-\d+\.loader-rank\d+(\.tmp\.\d+)?)");
  RunDirContents c;
  std::error_code ec;
  if (!fs::is_directory(out, ec)) return c;
  for (const fs::directory_entry& e : fs::directory_iterator(out)) {
    const std::string name = e.path().filename().string();
    std::smatch m;
    if (!std::regex_match(name, kRunEntry)) {
      c.foreign.push_back(name);
      continue;
    }
    c.run_entries.push_back(name);
    if (std::regex_match(name, m, kStep) && core::FileExists(e.path().string() + "/trainer.json") &&
        core::FileExists(e.path().string() + "/model.safetensors"))
      c.checkpoints.emplace_back(std::stoll(m[1].str()), name);
  }
  std::sort(c.checkpoints.begin(), c.checkpoints.end());
  std::sort(c.run_entries.begin(), c.run_entries.end());
  std::sort(c.foreign.begin(), c.foreign.end());
  return c;
}

// "latest -> step-000400, 3 checkpoints, metrics.jsonl, ..." for error messages.
std::string DescribeRun(const std::string& out, const RunDirContents& c) {
  std::vector<std::string> parts;
  if (core::FileExists(out + "/latest")) {
    std::string name = core::ReadFile(out + "/latest");
    while (!name.empty() && std::isspace(static_cast<unsigned char>(name.back()))) name.pop_back();
    parts.push_back("latest -> " + name);
  }
  parts.push_back(fmt::format("{} checkpoint{}", c.checkpoints.size(),
                              c.checkpoints.size() == 1 ? "" : "s"));
  for (const char* f : {"metrics.jsonl", "cost.json", "provenance.json"})
    if (core::FileExists(out + "/" + f)) parts.push_back(f);
  return fmt::format("{}", fmt::join(parts, ", "));
}

// Keeps the records of steps 1..`step` in <out>/metrics.jsonl (those after the checkpoint a run
// resumes from were trained again, or never saved) and drops torn lines.
void TruncateMetrics(const std::string& out, int64_t step) {
  const std::string path = out + "/metrics.jsonl";
  if (!core::FileExists(path)) return;
  std::istringstream in(core::ReadFile(path));
  std::string kept, line;
  while (std::getline(in, line)) {
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (j.is_object() && j.contains("step") && j["step"].is_number_integer() &&
        j["step"].get<int64_t>() <= step)
      kept += line + "\n";
  }
  core::WriteFileAtomic(path, kept);
}

// Only the lead process (RANK unset or 0) of a data-parallel run prepares the run directory.
bool LeadProcess() {
  const char* rank = std::getenv("RANK");
  return rank == nullptr || std::string(rank).empty() || std::string(rank) == "0";
}

// Decides what `request` does with the run directory `out` before anything is written: a
// directory holds exactly one run. Returns the checkpoint to resume from ("" = start fresh).
//  - nothing of a run there: start fresh;
//  - --overwrite: delete the old run's entries first (refused when the directory also holds files
//    no run writes, so a mistyped --out cannot delete someone's folder);
//  - --resume: continue from the newest complete checkpoint (also when `latest` is missing, e.g.
//    a kill between a checkpoint's rename and `latest`); with no checkpoint, start again
//    (only over the same run config: the earlier attempt's cost and provenance are kept);
//  - neither: refuse, naming what is there.
std::string PrepareRunDir(const TrainRequest& req, const RunConfig& rc) {
  const std::string& out = rc.train.out;
  const RunDirContents c = InspectRunDir(out);
  if (c.empty()) return "";
  MUVLA_CHECK(!(req.resume && req.overwrite), "--resume and --overwrite exclude each other");
  if (req.overwrite) {
    MUVLA_CHECK(c.foreign.empty(), "--overwrite: {} also holds entries no training run writes "
                "({}); not deleting it. Remove them, or choose another --out", out,
                fmt::join(c.foreign, ", "));
    for (const std::string& name : c.run_entries) fs::remove_all(out + "/" + name);
    std::printf("--overwrite: removed the old run in %s (%zu entries)\n", out.c_str(),
                c.run_entries.size());
    return "";
  }
  MUVLA_CHECK(req.resume, "{} already holds a run ({}); pass --resume to continue it or "
              "--overwrite to replace it, or choose another --out", out, DescribeRun(out, c));
  if (c.checkpoints.empty()) {
    const std::string path = out + "/run_config.json";
    MUVLA_CHECK(!core::FileExists(path) ||
                    core::ReadJsonFile(path) == nlohmann::json::parse(RunConfigJson(rc)),
                "--resume: {} holds an unfinished run (no checkpoint yet) of another run config "
                "(its run_config.json differs); pass --overwrite to replace it", out);
    TruncateMetrics(out, 0);
    return "";
  }
  const auto& [step, name] = c.checkpoints.back();
  const std::string dir = out + "/" + name;
  if (train::ResolveCheckpointOrEmpty(out) != dir) {
    std::printf("--resume: %s/latest is missing or older; resuming from %s, the newest complete "
                "checkpoint\n", out.c_str(), name.c_str());
    core::WriteFileAtomic(out + "/latest", name + "\n");
  }
  TruncateMetrics(out, step);
  return dir;
}

}  // namespace

std::pair<data::NormStats, model::Tokenizer> StatsAndVocabulary(const RunConfig& rc,
                                                                const data::EpisodePool& pool,
                                                                const std::string& checkpoint) {
  if (!checkpoint.empty()) {
    train::LoadedCheckpoint ck = train::LoadCheckpoint(checkpoint);
    return {ck.stats, ck.tokenizer};
  }
  std::vector<std::string> texts;
  for (const auto& ep : pool.episodes()) texts.push_back(ep.instruction);
  return {pool.ComputeStats(rc.train.gripper_normalized, "muvla_combined"),
          model::Tokenizer::Build(texts, rc.model.vocab_size)};
}

std::vector<std::string> TrainCommandArgs(const TrainRequest& req, int threads) {
  std::vector<std::string> args = {"train", "--config", req.config, "--out", req.out};
  if (req.resume) args.push_back("--resume");
  if (req.overwrite) args.push_back("--overwrite");
  if (!req.init.empty()) {
    args.push_back("--init");
    args.push_back(req.init);
  }
  if (threads > 0) {
    args.push_back("--threads");
    args.push_back(std::to_string(threads));
  }
  for (const std::string& s : req.set) {
    args.push_back("--set");
    args.push_back(s);
  }
  return args;
}

std::string TrainCondition(const TrainRequest& args) {
  // SIGTERM / SIGINT: a checkpoint after the step in progress, then exit 128 + signal. Caught
  // from the start: a signal during loading is not lost (nor ignored, as a background job's
  // inherited SIGINT disposition would have it)
  const core::StopSignals stop_signals;
  RunConfig rc = LoadRunConfig(args.config, args.set);
  if (!args.out.empty()) rc.train.out = args.out;
  if (args.steps > 0) rc.train.steps = args.steps;
  if (!args.init.empty()) rc.train.init = args.init;
  if (args.threads > 0) rc.train.threads = args.threads;
  rc.train.Validate();
  if (rc.train.threads > 0) torch::set_num_threads(rc.train.threads);
  MUVLA_CHECK(!rc.train.data.empty(), "{}: [train] data lists no episode directory", args.config);

  const std::string resume_from = LeadProcess() ? PrepareRunDir(args, rc)
                                  : args.resume ? train::ResolveCheckpointOrEmpty(rc.train.out)
                                                : "";
  const bool resuming = !resume_from.empty();
  auto pool = data::EpisodePool::Load(rc.train.data);
  // statistics and vocabulary are fixed by the run's first checkpoint (or the --init one)
  const auto [stats, tokenizer] =
      StatsAndVocabulary(rc, *pool, resuming ? resume_from : rc.train.init);
  PrintResolvedConfig(rc, pool->episodes().size(), pool->num_steps());
  train::Trainer trainer(rc.model, rc.train, pool, stats, tokenizer);
  if (resuming) trainer.Resume(resume_from);
  if (const int sig = core::StopSignals::received())
    throw core::Interrupted(fmt::format("training stopped by signal {} before its first step: {}",
                                        sig, resuming ? "the run is as it was" : "nothing saved"),
                            sig);
  core::MakeDirs(rc.train.out);
  core::WriteFileAtomic(rc.train.out + "/run_config.json", RunConfigJson(rc));
  AppendProvenance(args, rc.train.out);
  // cost.json is brought up to date before every checkpoint and at least every 30 s, so that a
  // killed process's time still counts (the earlier processes' totals are read once, here)
  const TrainingCost before = ReadTrainingCost(rc.train.out);
  const auto start = std::chrono::steady_clock::now();
  auto last_write = start;
  const auto write_cost = [&] {
    last_write = std::chrono::steady_clock::now();
    WriteTrainingCost(rc, before, trainer.step(),
                      std::chrono::duration<double>(last_write - start).count());
  };
  try {
    trainer.Run(0, [&](const train::StepMetrics& m) {
      const int64_t every = rc.train.checkpoint_every;
      if ((every > 0 && m.step % every == 0) ||
          std::chrono::steady_clock::now() - last_write > std::chrono::seconds(30))
        write_cost();
    });
  } catch (const core::Interrupted&) {
    write_cost();
    throw;
  }
  write_cost();
  const std::string checkpoint = train::ResolveCheckpoint(rc.train.out);
  std::printf("trained %lld steps; checkpoint: %s\n", (long long)trainer.step(),
              checkpoint.c_str());
  return checkpoint;
}

}  // namespace muvla::cli
