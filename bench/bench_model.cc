// Benchmarks of the VLA on this machine (Google Benchmark):
//   BM_MatmulPeak/N      torch::mm of N×N float32: the machine's achievable GFLOP/s (the
//                         physical limit the model's throughput is compared against)
//   BM_TrainStep/B/K     one optimizer step of the default synthetic model (K batches of B,
//                         forward + backward + AdamW), reported as GFLOP/s (3× forward FLOPs)
//   BM_InferenceStep     one receding-horizon query (batch 1, no grad), GFLOP/s and ms
// Run: build/bench/bench_model --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include "core/process.h"
#include "model/config.h"
#include "model/vla.h"
#include "train/trainer.h"
#include "train/write_rule.h"

namespace {

using muvla::model::ModelConfig;

// The model of configs/synthetic-base.toml.
ModelConfig DefaultModel() {
  ModelConfig c;
  c.image_size = 32;
  c.patch_size = 8;
  c.vocab_size = 64;
  c.memory_tokens = 8;
  return c;
}

constexpr int64_t kTextTokens = 24;

muvla::train::TrainBatch RandomBatch(const ModelConfig& c, int64_t B) {
  muvla::train::TrainBatch b;
  b.input.images = torch::rand({B, c.num_images(), 3, c.image_size, c.image_size});
  b.input.proprio = torch::randn({B, c.proprio_dim});
  b.input.text = torch::randint(4, c.vocab_size, {B, kTextTokens}, torch::kLong);
  b.input.text_len = torch::full({B}, kTextTokens, torch::kLong);
  b.is_first = torch::zeros({B}, torch::kUInt8);
  b.target = torch::randn({B, c.chunk, c.action_dim});
  b.mask = torch::ones({B, c.chunk});
  b.phases.assign(size_t(B), "act");
  return b;
}

void BM_MatmulPeak(benchmark::State& state) {
  const int64_t n = state.range(0);
  torch::Tensor a = torch::randn({n, n}), b = torch::randn({n, n});
  for (auto _ : state) benchmark::DoNotOptimize(torch::mm(a, b));
  state.counters["GFLOP/s"] =
      benchmark::Counter(2.0 * n * n * n * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_MatmulPeak)->Arg(128)->Arg(256)->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond);

void BM_TrainStep(benchmark::State& state) {
  torch::manual_seed(0);
  const int64_t B = state.range(0);
  const int K = int(state.range(1));
  ModelConfig c = DefaultModel();
  muvla::model::Vla vla(c);
  muvla::train::TbpttRule rule(K);
  torch::optim::AdamW opt(vla->parameters(), torch::optim::AdamWOptions(5e-4));
  std::vector<muvla::train::TrainBatch> batches;
  for (int k = 0; k < K; ++k) batches.push_back(RandomBatch(c, B));
  torch::Tensor memory = vla->InitialMemory(B).detach().clone();
  auto step = [&] {
    opt.zero_grad();
    torch::Tensor acc;
    for (int k = 0; k < K; ++k) {
      auto s = muvla::train::ForwardStep(*vla, rule, batches[size_t(k)], memory);
      acc = acc.defined() ? acc + s.loss / K : s.loss / K;
    }
    acc.backward();
    memory = memory.detach();
    opt.step();
  };
  // One untimed step first: the first one takes the activations' memory from the kernel, page
  // faults and all (at K = 8, 4.7 s against 1.35 s for the next ones on this VM). A timed loop
  // of one iteration (K = 8 runs ~1 s per step) measured that instead of the training rate.
  step();
  for (auto _ : state) step();
  const double flops = 3.0 * muvla::model::ForwardFlops(c, kTextTokens) * B * K;
  state.counters["GFLOP/s"] = benchmark::Counter(flops * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["samples/s"] = benchmark::Counter(double(B * K), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_TrainStep)->Args({16, 1})->Args({16, 2})->Args({16, 8})->Args({4, 2})
    ->Unit(benchmark::kMillisecond)->MinTime(3.0);

void BM_InferenceStep(benchmark::State& state) {
  torch::manual_seed(0);
  ModelConfig c = DefaultModel();
  muvla::model::Vla vla(c);
  vla->eval();
  auto b = RandomBatch(c, 1);
  torch::NoGradGuard g;
  torch::Tensor memory = vla->InitialMemory(1).clone();
  for (int i = 0; i < 5; ++i) {  // untimed warm-up, as in BM_TrainStep
    b.input.memory = memory;
    memory = vla->forward(b.input).memory;
  }
  for (auto _ : state) {
    b.input.memory = memory;
    auto out = vla->forward(b.input);
    memory = out.memory;  // receding horizon: memory advances every query
    benchmark::DoNotOptimize(out.actions.data_ptr<float>());
  }
  state.counters["GFLOP/s"] = benchmark::Counter(muvla::model::ForwardFlops(c, kTextTokens) * 1e-9,
                                                 benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_InferenceStep)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

int main(int argc, char** argv) {
  muvla::core::ConfigureProcess();  // one BLAS thread, the heap keeps freed activations
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
