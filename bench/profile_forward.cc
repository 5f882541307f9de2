// Where a policy query's time goes, op by op: runs a checkpoint's forward at batch B (the
// evaluation's path: no grad, the memory advancing every query) under libtorch's profiler and
// prints the ops by self CPU time, with their share of the profiled wall time and calls per query.
//
//   profile_forward CHECKPOINT [--batch B] [--queries N] [--compute float32|bfloat16]
//                   [--threads T] [--inference-mode] [--trace FILE.json]
//
// Inputs are random images and proprio with the task's instruction length (12 tokens): op costs
// do not depend on the pixel values. --trace keeps the profiler's chrome trace (otherwise a
// temporary file of the process's own, removed after).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <string>

#include <fmt/format.h>
#include <torch/csrc/autograd/profiler_legacy.h>
#include <torch/torch.h>

#include "profile_table.h"
#include "core/error.h"
#include "core/process.h"
#include "model/vla.h"
#include "train/checkpoint.h"

using namespace muvla;

namespace {

struct Args {
  std::string checkpoint, compute, trace;
  int64_t batch = 5;
  int queries = 50, threads = 1;
  bool inference_mode = false;
};

Args Parse(int argc, char** argv) {
  MUVLA_CHECK(argc >= 2, "usage: profile_forward CHECKPOINT [--batch B] [--queries N] [--compute "
              "float32|bfloat16] [--threads T] [--inference-mode] [--trace FILE.json]");
  Args a;
  a.checkpoint = argv[1];
  for (int i = 2; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&] {
      MUVLA_CHECK(i + 1 < argc, "profile_forward: {} needs a value", k);
      return std::string(argv[++i]);
    };
    if (k == "--batch") a.batch = std::stoll(value());
    else if (k == "--queries") a.queries = std::stoi(value());
    else if (k == "--compute") a.compute = value();
    else if (k == "--threads") a.threads = std::stoi(value());
    else if (k == "--trace") a.trace = value();
    else if (k == "--inference-mode") a.inference_mode = true;
    else MUVLA_FAIL("profile_forward: unknown argument '{}'", k);
  }
  MUVLA_CHECK(a.batch >= 1 && a.queries >= 1 && a.threads >= 1,
              "profile_forward: --batch, --queries and --threads must be >= 1");
  return a;
}

}  // namespace

int main(int argc, char** argv) try {
  core::ConfigureProcess();
  const Args args = Parse(argc, argv);
  torch::set_num_threads(args.threads);
  auto ck = train::LoadCheckpoint(args.checkpoint);
  if (!args.compute.empty()) ck.model->set_compute(args.compute);
  const model::ModelConfig& c = ck.model_config;
  const int64_t B = args.batch, T = 12;
  torch::manual_seed(0);
  model::VlaInput in;
  in.images = torch::rand({B, c.num_images(), 3, c.image_size, c.image_size});
  in.proprio = torch::randn({B, c.proprio_dim});
  in.text = torch::randint(4, c.vocab_size, {B, T}, torch::kLong);
  in.text_len = torch::full({B}, T, torch::kLong);
  torch::NoGradGuard no_grad;
  c10::optional<c10::InferenceMode> inference;
  if (args.inference_mode) inference.emplace();
  torch::Tensor memory = ck.model->InitialMemory(B).clone();
  auto query = [&] {
    in.memory = memory;
    model::VlaOutput out = ck.model->forward(in);
    memory = out.memory;
    return out.actions.sum().item<float>();
  };
  for (int i = 0; i < 5; ++i) query();  // warm-up: allocations, oneDNN's kernel generation

  // untimed by the profiler first: the plain wall time per query
  auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < args.queries; ++i) query();
  const double plain_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() /
      args.queries;

  // without --trace, a file of this process's own, removed once read
  const std::string trace = args.trace.empty() ? fmt::format("/tmp/profile_forward_{}.json", getpid())
                                               : args.trace;
  t0 = std::chrono::steady_clock::now();
  {
    torch::autograd::profiler::RecordProfile profile(trace);
    for (int i = 0; i < args.queries; ++i) query();
  }
  const double profiled_us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();

  const bench::OpTable table = bench::SelfTimes(trace);
  if (args.trace.empty()) std::remove(trace.c_str());
  std::printf("%s: batch %lld, %d queries, %d thread(s), products %s%s\n", args.checkpoint.c_str(),
              (long long)B, args.queries, args.threads,
              args.compute.empty() ? c.compute.c_str() : args.compute.c_str(),
              args.inference_mode ? ", inference mode" : "");
  std::printf("wall per query: %.3f ms unprofiled, %.3f ms profiled; %d ops per query\n",
              plain_ms, profiled_us / 1000.0 / args.queries, table.total_calls / args.queries);
  bench::PrintOpTable(table, profiled_us, args.queries, "q");
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "%s\n", e.what());  // the messages name the program
  return 1;
}
