// Where a training step's time goes, op by op: builds the Trainer of a run file (as `muvla
// train` does, into a temporary run directory removed after), runs --warmup steps untimed, times
// --steps steps, then runs --steps more under libtorch's profiler and prints the ops by self CPU
// time with their share of the profiled wall time and calls per step, and the share of the
// backward pass (the top-level autograd nodes with what nests in them).
//
//   profile_train RUN_FILE [--set KEY=VALUE]... [--init CHECKPOINT] [--steps N] [--warmup W]
//                 [--threads T] [--trace FILE.json]
//
// The data are the run file's train.data (or a --set of it). Without --init the statistics and
// vocabulary come from the data, as a fresh `muvla train`.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <torch/csrc/autograd/profiler_legacy.h>
#include <torch/torch.h>

#include "cli/run_config.h"
#include "cli/train_runner.h"
#include "core/error.h"
#include "core/process.h"
#include "profile_table.h"
#include "train/trainer.h"

using namespace muvla;

namespace {

struct Args {
  std::string config, init, trace;
  std::vector<std::string> set;
  int steps = 5, warmup = 3, threads = 1;
};

Args Parse(int argc, char** argv) {
  MUVLA_CHECK(argc >= 2, "usage: profile_train RUN_FILE [--set KEY=VALUE]... [--init CHECKPOINT] "
              "[--steps N] [--warmup W] [--threads T] [--trace FILE.json]");
  Args a;
  a.config = argv[1];
  for (int i = 2; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&] {
      MUVLA_CHECK(i + 1 < argc, "profile_train: {} needs a value", k);
      return std::string(argv[++i]);
    };
    if (k == "--set") a.set.push_back(value());
    else if (k == "--init") a.init = value();
    else if (k == "--steps") a.steps = std::stoi(value());
    else if (k == "--warmup") a.warmup = std::stoi(value());
    else if (k == "--threads") a.threads = std::stoi(value());
    else if (k == "--trace") a.trace = value();
    else MUVLA_FAIL("profile_train: unknown argument '{}'", k);
  }
  MUVLA_CHECK(a.steps >= 1 && a.warmup >= 0 && a.threads >= 1,
              "profile_train: --steps and --threads must be >= 1, --warmup >= 0");
  return a;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) try {
  core::ConfigureProcess();
  const Args args = Parse(argc, argv);
  torch::set_num_threads(args.threads);
  cli::RunConfig rc = cli::LoadRunConfig(args.config, args.set);
  if (!args.init.empty()) rc.train.init = args.init;
  const std::string out = fmt::format("/tmp/profile_train_{}", getpid());
  rc.train.out = out;
  rc.train.steps = args.warmup + 2 * args.steps;
  rc.train.checkpoint_every = 0;
  rc.train.threads = args.threads;
  rc.train.Validate();
  MUVLA_CHECK(!rc.train.data.empty(), "{}: [train] data lists no episode directory", args.config);
  auto pool = data::EpisodePool::Load(rc.train.data);
  const auto [stats, tokenizer] = cli::StatsAndVocabulary(rc, *pool, rc.train.init);
  std::filesystem::create_directories(out);
  struct Cleanup {
    std::string dir;
    ~Cleanup() { std::filesystem::remove_all(dir); }
  } cleanup{out};
  train::Trainer trainer(rc.model, rc.train, pool, stats, tokenizer);
  for (int i = 0; i < args.warmup; ++i) trainer.TrainStep();

  std::vector<double> plain;  // untimed by the profiler first: the plain wall time per step
  for (int i = 0; i < args.steps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    trainer.TrainStep();
    plain.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  const std::string trace =
      args.trace.empty() ? out + "/trace.json" : args.trace;
  const auto t0 = std::chrono::steady_clock::now();
  {
    torch::autograd::profiler::RecordProfile profile(trace);
    for (int i = 0; i < args.steps; ++i) trainer.TrainStep();
  }
  const double profiled_us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  const bench::OpTable table = bench::SelfTimes(trace);
  const int64_t samples =
      rc.train.batch * rc.train.BatchesOf(1);  // samples per optimizer step
  std::printf("%s: %d steps of %lld samples, %d thread(s), products %s\n", args.config.c_str(),
              args.steps, (long long)samples, args.threads, rc.model.compute.c_str());
  std::printf("wall per step: %.1f ms unprofiled (median), %.1f ms profiled; %d ops per step; "
              "backward %.1f%%\n", Median(plain), profiled_us / 1000.0 / args.steps,
              table.total_calls / args.steps, 100.0 * table.backward_us / profiled_us);
  bench::PrintOpTable(table, profiled_us, args.steps, "step", 40);
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "%s\n", e.what());  // the messages name the program
  return 1;
}
