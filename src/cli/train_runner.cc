#include "cli/train_runner.h"

#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>

#include <nlohmann/json.hpp>

#include <torch/torch.h>

#include "cli/run_config.h"
#include "core/build_info.h"
#include "core/error.h"
#include "core/files.h"
#include "core/process.h"
#include "data/dataset.h"
#include "model/tokenizer.h"
#include "train/checkpoint.h"
#include "train/trainer.h"

namespace muvla::cli {

namespace {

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

// <out>/cost.json: what the run cost so far, over every session that trained it.
void WriteTrainingCost(const RunConfig& rc, int64_t steps, double session_wall_s) {
  const std::string path = rc.train.out + "/cost.json";
  double wall = 0, peak_mib = 0;
  int sessions = 0;
  if (core::FileExists(path)) {
    const nlohmann::json old =
        nlohmann::json::parse(core::ReadFile(path), nullptr, /*allow_exceptions=*/false);
    if (old.is_object()) {
      wall = old.value("wall_seconds", 0.0);
      peak_mib = old.value("peak_rss_mib", 0.0);
      sessions = old.value("sessions", 0);
    }
  }
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  const double rss_mib = double(ru.ru_maxrss) / 1024.0;  // Linux: kilobytes
  const int64_t batches = steps * rc.train.window() * rc.train.grad_accum;  // per rank
  nlohmann::json j = {
      {"format", "muvla-train-cost"},
      {"steps", steps},
      {"batches", batches},
      {"samples", batches * rc.train.batch},
      {"train_seconds", TrainSeconds(rc.train.out, steps)},
      {"wall_seconds", wall + session_wall_s},
      {"peak_rss_mib", std::max(peak_mib, rss_mib)},
      {"sessions", sessions + 1},
      {"threads", at::get_num_threads()},
      {"blas_threads", core::BlasThreads()},
  };
  core::WriteFileAtomic(path, j.dump(2) + "\n");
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

}  // namespace

std::vector<std::string> TrainCommandArgs(const TrainRequest& req, int threads) {
  std::vector<std::string> args = {"train", "--config", req.config, "--out", req.out};
  if (req.resume) args.push_back("--resume");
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
  RunConfig rc = LoadRunConfig(args.config, args.set);
  if (!args.out.empty()) rc.train.out = args.out;
  if (args.steps > 0) rc.train.steps = args.steps;
  if (!args.init.empty()) rc.train.init = args.init;
  if (args.threads > 0) rc.train.threads = args.threads;
  rc.train.Validate();
  if (rc.train.threads > 0) torch::set_num_threads(rc.train.threads);
  MUVLA_CHECK(!rc.train.data.empty(), "{}: [train] data lists no episode directory", args.config);

  auto pool = data::EpisodePool::Load(rc.train.data);
  data::NormStats stats;
  model::Tokenizer tokenizer;
  const std::string latest = rc.train.out + "/latest";
  const bool resuming = args.resume && core::FileExists(latest);
  if (resuming) {
    // statistics and vocabulary are fixed by the run's first checkpoint
    train::LoadedCheckpoint ck = train::LoadCheckpoint(rc.train.out);
    stats = ck.stats;
    tokenizer = ck.tokenizer;
  } else if (!rc.train.init.empty()) {
    train::LoadedCheckpoint ck = train::LoadCheckpoint(rc.train.init);
    stats = ck.stats;
    tokenizer = ck.tokenizer;
  } else {
    stats = pool->ComputeStats(rc.train.gripper_normalized, "muvla_combined");
    std::vector<std::string> texts;
    for (const auto& ep : pool->episodes()) texts.push_back(ep.instruction);
    tokenizer = model::Tokenizer::Build(texts, rc.model.vocab_size);
  }
  PrintResolvedConfig(rc, pool->episodes().size(), pool->num_steps());
  train::Trainer trainer(rc.model, rc.train, pool, stats, tokenizer);
  if (resuming) trainer.Resume(rc.train.out);
  core::MakeDirs(rc.train.out);
  core::WriteFileAtomic(rc.train.out + "/run_config.json", RunConfigJson(rc));
  AppendProvenance(args, rc.train.out);
  const auto start = std::chrono::steady_clock::now();
  trainer.Run();
  WriteTrainingCost(rc, trainer.step(),
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  const std::string checkpoint = train::ResolveCheckpoint(rc.train.out);
  std::printf("trained %lld steps; checkpoint: %s\n", (long long)trainer.step(),
              checkpoint.c_str());
  return checkpoint;
}

}  // namespace muvla::cli
